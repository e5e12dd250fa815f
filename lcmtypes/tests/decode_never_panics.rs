//! Random and mutated bytes never panic a decoder: generated or schema-driven.

use bound_types::TYPES;
use proptest::prelude::*;

fn valid_messages() -> Vec<Vec<u8>> {
    bound_types::example_messages()
}

#[test]
fn every_type_has_a_valid_message_to_mutate() {
    let fingerprints: std::collections::BTreeSet<[u8; 8]> =
        valid_messages().iter().map(|m| m[..8].try_into().unwrap()).collect();
    for t in TYPES {
        assert!(fingerprints.contains(&t.fingerprint.to_be_bytes()), "{} has no valid message in the fuzz set", t.name);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_bytes_behind_a_real_fingerprint(which in 0..TYPES.len(), body in proptest::collection::vec(any::<u8>(), 0..600)) {
        let t = &TYPES[which];
        let mut bytes = t.fingerprint.to_be_bytes().to_vec();
        bytes.extend(body);
        let _ = (t.reencode)(&bytes);
        let schema = bound_types::schema_with(&[]).unwrap();
        let _ = lcm_gen_rs::dynamic::decode(&schema, t.name, &bytes);
    }

    #[test]
    fn mutated_valid_messages(which in 0..10usize, flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8), cut in any::<usize>()) {
        let mut bytes = valid_messages()[which].clone();
        for (at, v) in flips {
            let i = 8 + at % (bytes.len() - 8);
            bytes[i] ^= v;
        }
        bytes.truncate(8 + cut % (bytes.len() - 7));
        for t in TYPES {
            let _ = (t.reencode)(&bytes);
        }
        let schema = bound_types::schema_with(&[]).unwrap();
        for t in TYPES {
            let _ = lcm_gen_rs::dynamic::decode(&schema, t.name, &bytes);
        }
    }
}

#[test]
fn every_valid_message_round_trips() {
    for bytes in valid_messages() {
        let fp = lcm_codec::fingerprint_of(&bytes).unwrap();
        let t = TYPES.iter().find(|t| t.fingerprint == fp).unwrap();
        assert_eq!((t.reencode)(&bytes).unwrap(), bytes, "{}", t.name);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// Decoding into a message that held other values (longer or shorter strings and
    /// arrays) gives exactly what decoding afresh gives.
    #[test]
    fn decode_into_a_used_message_equals_decode(
        names in proptest::collection::vec("[a-z_]{0,12}", 0..6),
        old_names in proptest::collection::vec("[a-z_]{0,20}", 0..9),
        source in "[a-z0-9]{0,16}",
        old_source in "[a-z0-9]{0,16}",
        q in proptest::array::uniform12(-3.0f32..3.0),
    ) {
        use bound_types::bound::{A1State, ProcessStatus};
        use lcm_codec::Message;
        let status = |names: &[String]| ProcessStatus {
            name: names.join("-"),
            n_counters: names.len() as i32,
            counter_names: names.to_vec(),
            counter_values: (0..names.len() as i64).collect(),
            ..Default::default()
        };
        let fresh = status(&names);
        let mut used = status(&old_names);
        used.decode_into(&fresh.encode().unwrap()).unwrap();
        prop_assert_eq!(&used, &fresh);
        let state = A1State { source: source.clone(), q, tick: 7, ..Default::default() };
        let mut used = A1State { source: old_source, q: [9.0; 12], ..Default::default() };
        used.decode_into(&state.encode().unwrap()).unwrap();
        prop_assert_eq!(used, state);
    }
}

#[test]
fn decode_into_refuses_what_decode_refuses() {
    use bound_types::bound::{A1Command, A1State};
    use lcm_codec::Message;
    let mut s = A1State::default();
    assert!(s.decode_into(&A1Command::default().encode().unwrap()).is_err(), "a foreign fingerprint");
    let mut bytes = A1State::default().encode().unwrap();
    bytes.push(0);
    assert!(s.decode_into(&bytes).is_err(), "a trailing byte");
}
