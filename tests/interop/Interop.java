// Interop partner for bound's tests, built against Debian's lcm-gen Java
// output and lcm.jar.
//   Interop hashes CLASS...              print "CLASS <fingerprint hex>"
//   Interop publish CLASS CHANNEL HEX N  decode HEX with the generated class, publish it N times
import lcm.lcm.LCM;
import lcm.lcm.LCMEncodable;

public class Interop {
    public static void main(String[] args) throws Exception {
        if (args[0].equals("hashes")) {
            for (int i = 1; i < args.length; i++) {
                long fp = Class.forName(args[i]).getField("LCM_FINGERPRINT").getLong(null);
                System.out.printf("%s %016x%n", args[i], fp);
            }
            return;
        }
        if (args[0].equals("publish")) {
            byte[] bytes = unhex(args[3]);
            Object msg = Class.forName(args[1]).getConstructor(byte[].class).newInstance(bytes);
            LCM lcm = LCM.getSingleton();
            for (int i = 0; i < Integer.parseInt(args[4]); i++) {
                lcm.publish(args[2], (LCMEncodable) msg);
                Thread.sleep(10);
            }
            lcm.close();
            return;
        }
        System.err.println("usage: see the comment at the top of Interop.java");
        System.exit(2);
    }

    static byte[] unhex(String s) {
        byte[] b = new byte[s.length() / 2];
        for (int i = 0; i < b.length; i++) b[i] = (byte) Integer.parseInt(s.substring(2 * i, 2 * i + 2), 16);
        return b;
    }
}
