"""Interop partner for bound's tests, using lcm-gen's Python output and
the lcm Python module.

    interop.py hashes TYPE...             print "package.type <fingerprint hex>"
    interop.py publish TYPE CHANNEL HEX N decode HEX with the generated class, publish it N times
"""
import importlib
import sys
import time

import lcm


def load(full_name):
    package, name = full_name.rsplit(".", 1)
    return getattr(importlib.import_module(package + "." + name), name)


def main(argv):
    if argv[1] == "hashes":
        for t in argv[2:]:
            fp = int.from_bytes(load(t)._get_packed_fingerprint(), "big")
            print("%s %016x" % (t, fp))
        return 0
    if argv[1] == "publish":
        cls = load(argv[2])
        msg = cls.decode(bytes.fromhex(argv[4]))
        lc = lcm.LCM()
        for _ in range(int(argv[5])):
            lc.publish(argv[3], msg.encode())
            time.sleep(0.01)
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
