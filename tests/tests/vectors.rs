//! The generated Rust types against the bytes and fingerprints Debian's
//! lcm-gen produced (`../shared/testdata/lcm/expected.txt`).

use bound_tests::testdata::exlcm::{Example, Node, Path, Point};
use bound_tests::{repo_root, unhex};
use lcm_codec::{DecodeError, Message};

fn expected() -> String {
    std::fs::read_to_string(repo_root().join("../shared/testdata/lcm/expected.txt")).expect("expected.txt")
}

fn expected_fingerprint(type_name: &str) -> u64 {
    let text = expected();
    let line = text.lines().find(|l| l.starts_with(&format!("{type_name} "))).expect("type listed");
    u64::from_str_radix(line.split_whitespace().nth(2).unwrap(), 16).unwrap()
}

fn example_bytes() -> Vec<u8> {
    let text = expected();
    unhex(text.lines().find_map(|l| l.strip_prefix("example_t_bytes ")).expect("bytes line"))
}

fn example() -> Example {
    Example {
        timestamp: 0x0102030405060708,
        position: [1.0, 2.0, 3.0],
        orientation: [1.0, 0.0, 0.0, 0.0],
        num_ranges: 2,
        ranges: vec![1, -2],
        name: "hi".into(),
        enabled: true,
    }
}

#[test]
fn fingerprints_equal_lcm_gen() {
    assert_eq!(Example::FINGERPRINT, expected_fingerprint("exlcm.example_t"));
    assert_eq!(Point::FINGERPRINT, expected_fingerprint("exlcm.point_t"));
    assert_eq!(Path::FINGERPRINT, expected_fingerprint("exlcm.path_t"));
    assert_eq!(Node::FINGERPRINT, expected_fingerprint("exlcm.node_t"));
}

#[test]
fn example_encodes_to_the_lcm_gen_bytes_and_back() {
    let bytes = example_bytes();
    assert_eq!(bytes.len(), 88);
    assert_eq!(example().encode().unwrap(), bytes);
    assert_eq!(Example::decode(&bytes).unwrap(), example());
}

#[test]
fn short_long_and_foreign_data_are_errors() {
    let bytes = example_bytes();
    for cut in 0..bytes.len() {
        // Cut inside a value: truncated; cut just after a length member: the
        // array it sizes cannot fit in what is left.
        let err = Example::decode(&bytes[..cut]).unwrap_err();
        assert!(matches!(err, DecodeError::Truncated { .. } | DecodeError::BadLength { .. }), "cut at {cut}: {err}");
    }
    let mut long = bytes.clone();
    long.push(0);
    assert!(matches!(Example::decode(&long), Err(DecodeError::TrailingBytes { extra: 1, .. })));
    assert!(matches!(Point::decode(&bytes), Err(DecodeError::WrongFingerprint { .. })));
    let mut forged = bytes.clone();
    forged[8 + 8 + 24 + 32..8 + 8 + 24 + 32 + 4].copy_from_slice(&i32::MAX.to_be_bytes());
    assert!(matches!(Example::decode(&forged), Err(DecodeError::BadLength { .. })));
}

#[test]
fn nested_multidimensional_and_recursive_types_round_trip() {
    let path = Path {
        utime: -5,
        n: 2,
        pts: vec![Point { x: 1.0, y: 2.0 }, Point { x: -1.0, y: 0.5 }],
        origin: Point { x: 3.0, y: 4.0 },
        blob: [[1, 2, 3], [4, 5, 6]],
        f: 1.5,
        i8: -7,
    };
    assert_eq!(Path::MAXN, 10);
    let bytes = path.encode().unwrap();
    assert_eq!(bytes.len(), 8 + 8 + 4 + 32 + 16 + 6 + 4 + 1);
    assert_eq!(Path::decode(&bytes).unwrap(), path);
    let tree = Node { nchildren: 1, children: vec![Node { nchildren: 0, children: vec![] }] };
    assert_eq!(Node::decode(&tree.encode().unwrap()).unwrap(), tree);
}
