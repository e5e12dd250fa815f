//! Cross-check with Debian's `lcm-gen -c` and liblcm: fingerprints, and the
//! bytes of a filled sample message of every type, both ways.

use bound_tests::sample::{c_fill_functions, c_type, sample_json};
use bound_tests::{
    bound_on, have, hex, lcm_gen, require_private_netns, run_ok, schema, spawn_ready, spy_channel, spy_lines,
};
use lcm_gen_rs::fingerprint::fingerprint;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

/// Builds the C interop program once per test binary; returns its path.
fn interop() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        assert!(have("cc"), "a C compiler is needed for the lcm-gen cross-check");
        let dir = tempfile::Builder::new().prefix("bound-c-").tempdir().unwrap().keep();
        let gen = dir.join("gen");
        std::fs::create_dir_all(&gen).unwrap();
        let g = gen.display().to_string();
        lcm_gen(&["-c", "--c-cpath", &g, "--c-hpath", &g], &[]);
        let schema = schema();
        let mut inc = String::new();
        for s in &schema.structs {
            writeln!(inc, "#include \"{}.h\"", c_type(&s.full_name())).unwrap();
        }
        inc.push_str(&c_fill_functions(&schema));
        for s in &schema.structs {
            let t = c_type(&s.full_name());
            writeln!(
                inc,
                "static int enc_{t}(uint8_t **out) {{ {t} m; memset(&m, 0, sizeof m); int64_t k = 0; fill_{t}(&m, &k);\n\
                 int n = {t}_encoded_size(&m); *out = malloc(n); return {t}_encode(*out, 0, n, &m) < 0 ? -1 : n; }}\n\
                 static int check_{t}(const uint8_t *buf, int len) {{ {t} m; if ({t}_decode(buf, 0, len, &m) != len) return 2;\n\
                 int n = {t}_encoded_size(&m); uint8_t *re = malloc(n); {t}_encode(re, 0, n, &m); {t}_decode_cleanup(&m);\n\
                 uint8_t *ref; int rn = enc_{t}(&ref); return (n == rn && memcmp(re, ref, n) == 0) ? 0 : 1; }}"
            )
            .unwrap();
        }
        inc.push_str("static const type_entry TYPES[] = {\n");
        for s in &schema.structs {
            let t = c_type(&s.full_name());
            writeln!(inc, "    {{\"{}\", __{t}_get_hash, enc_{t}, check_{t}}},", s.full_name()).unwrap();
        }
        inc.push_str("};\n");
        std::fs::write(gen.join("types.inc"), inc).unwrap();
        let src = bound_tests::repo_root().join("tests/interop/interop.c");
        let bin = dir.join("interop");
        let c_files: Vec<PathBuf> = std::fs::read_dir(&gen).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "c")).collect();
        run_ok(Command::new("cc").args(["-O1", "-Wall", "-o"]).arg(&bin).arg(&src).args(&c_files).arg("-I").arg(&gen).arg("-llcm"));
        bin
    })
}

fn interop_out(args: &[&str]) -> String {
    String::from_utf8(run_ok(Command::new(interop()).args(args)).stdout).unwrap()
}

#[test]
fn every_fingerprint_equals_lcm_gen_c() {
    let c = interop_out(&["hashes"]);
    let schema = schema();
    let mut compared = 0;
    for line in c.lines() {
        let (name, fp) = line.split_once(' ').unwrap();
        assert_eq!(format!("{:016x}", fingerprint(&schema, name)), fp, "{name}");
        compared += 1;
    }
    assert_eq!(compared, schema.structs.len());
    // And `bound types` prints the same.
    let out = String::from_utf8(run_ok(bound_tests::bound().arg("types")).stdout).unwrap();
    for line in c.lines() {
        let (name, fp) = line.split_once(' ').unwrap();
        assert!(out.lines().any(|l| l == format!("{name} 0x{fp}")), "bound types lacks {name} 0x{fp}:\n{out}");
    }
}

#[test]
fn sample_bytes_agree_both_ways() {
    let schema = schema();
    for s in &schema.structs {
        let name = s.full_name();
        let c_bytes = interop_out(&["encode", &name]).trim().to_string();
        let rust_bytes = lcm_gen_rs::dynamic::encode(&schema, &name, &sample_json(&schema, &name)).unwrap();
        assert_eq!(hex(&rust_bytes), c_bytes, "{name}: Rust and C encode the sample differently");
        // The generated Rust type decodes C's bytes and encodes them back unchanged.
        let info = bound_types::TYPES.iter().find(|t| t.name == name).expect("generated");
        assert_eq!(
            (info.reencode)(&bound_tests::unhex(&c_bytes)).unwrap(),
            rust_bytes,
            "{name}: generated Rust round trip"
        );
        // C decodes the Rust bytes into its own sample.
        run_ok(Command::new(interop()).args(["check", &name, &hex(&rust_bytes)]));
    }
}

#[test]
fn generated_rust_fields_hold_the_c_values() {
    use bound_types::bound::{A1State, ProcessStatus};
    use lcm_codec::Message;
    let bytes = bound_tests::unhex(&interop_out(&["encode", "bound.a1_state_t"]));
    let s = A1State::decode(&bytes).unwrap();
    // Leaves in order: utime (k=0), tick (1), source (2), q[0..12] (3..15), dq (15..27), ...
    assert_eq!((s.utime, s.tick, s.source.as_str()), (3, (1 << 40) + 3, "s2"));
    assert_eq!((s.q[0], s.q[11], s.dq[0]), (3.0 * 0.5 + 0.25, 14.0 * 0.5 + 0.25, 15.0 * 0.5 + 0.25));
    let bytes = bound_tests::unhex(&interop_out(&["encode", "bound.process_status_t"]));
    let p = ProcessStatus::decode(&bytes).unwrap();
    assert_eq!((p.n_counters, p.counter_names.as_slice()), (2, ["s8".to_string(), "s9".to_string()].as_slice()));
}

/// A C program publishing through liblcm is shown correctly by `bound spy`.
#[test]
fn spy_shows_what_a_liblcm_program_publishes() {
    require_private_netns();
    let url = "udpm://239.255.76.67:17611?ttl=0";
    // Until the 20 messages are in (a minute at most): the publisher is waited for, not raced.
    let spy = spawn_ready(bound_on(url).args(["spy", "--once", "--json", "--seconds", "60", "--count", "20"]));
    run_ok(Command::new(interop()).env("LCM_DEFAULT_URL", url).args(["publish", "bound.a1_state_t", "A1_STATE", "20"]));
    let out = spy.wait_with_output().unwrap();
    let lines = spy_lines(&out.stdout);
    let line = spy_channel(&lines, "A1_STATE").unwrap_or_else(|| panic!("spy heard nothing on A1_STATE: {lines:?}"));
    let schema = schema();
    assert_eq!(line["type"], "bound.a1_state_t");
    assert_eq!(line["count"], 20);
    assert_eq!(line["last"], sample_json(&schema, "bound.a1_state_t"));
    let hz = line["hz"].as_f64().unwrap();
    assert!(hz > 20.0 && hz < 110.0, "about 100 Hz expected (10 ms sleeps), got {hz}");
}

/// `bound send` publishes; a liblcm subscriber receives the sample intact.
#[test]
fn a_liblcm_program_receives_what_bound_sends() {
    require_private_netns();
    let url = "udpm://239.255.76.67:17612?ttl=0";
    let mut sub = Command::new(interop())
        .env("LCM_DEFAULT_URL", url)
        .args(["subscribe", "bound.process_status_t", "BOUND_STATUS", "3000"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut ready = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(sub.stdout.as_mut().unwrap()), &mut ready).unwrap();
    assert_eq!(ready.trim(), "ready");
    let schema = schema();
    let json = sample_json(&schema, "bound.process_status_t").to_string();
    run_ok(bound_on(url).args([
        "send",
        "BOUND_STATUS",
        "--type",
        "bound.process_status_t",
        "--json",
        &json,
        "--count",
        "5",
    ]));
    assert!(sub.wait().unwrap().success(), "the C subscriber did not receive the sample");
}
