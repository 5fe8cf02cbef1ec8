//! Damaged checkpoints: truncated, with another version, with trailing bytes or with any
//! byte of the head of the state altered, each is refused with a message, never a panic.

use jam::engine::testing::random_gas;
use jam::engine::{CellControl, Engine, EngineError, EngineParams, Material};

const KN: f64 = 1.0e5;

/// A small gas compressed for a few hundred steps: a checkpoint with some contacts.
fn saved() -> Vec<u8> {
    let gas = random_gas(200, 0.35, 1.0e-3, 0.2, 2650.0, 11).unwrap();
    let material = Material {
        kn_n_per_m: KN,
        ks_n_per_m: 0.5 * KN,
        friction: 0.3,
    };
    let mut e = Engine::new(&gas, material, EngineParams::default()).unwrap();
    e.set_control(CellControl::isotropic_strain_rate(3e-4 / e.dt_s()))
        .unwrap();
    e.run(300).unwrap();
    e.checkpoint()
}

/// The message of a refused restore.
fn refusal(bytes: &[u8]) -> String {
    match Engine::restore(bytes) {
        Err(EngineError::Checkpoint(m)) => m,
        Err(e) => panic!("not a checkpoint error: {e}"),
        Ok(_) => panic!("damaged bytes were restored"),
    }
}

#[test]
fn truncated_checkpoints_are_refused_with_a_message() {
    let bytes = saved();
    assert!(Engine::restore(&bytes).is_ok());
    let n = bytes.len();
    for cut in [0, 7, 8, 11, 12, 13, 100, n / 2, n - 9, n - 1] {
        let m = refusal(&bytes[..cut]);
        assert!(m.contains("truncated"), "cut at {cut} of {n}: {m}");
    }
}

#[test]
fn another_version_is_refused_naming_both() {
    let mut bytes = saved();
    for version in [3u32, 5, u32::MAX] {
        bytes[8..12].copy_from_slice(&version.to_le_bytes());
        let m = refusal(&bytes);
        assert!(
            m.contains(&format!("checkpoint version {version}, this build reads 4")),
            "{m}"
        );
    }
}

#[test]
fn trailing_bytes_and_a_bad_magic_are_refused() {
    let mut bytes = saved();
    bytes.extend_from_slice(&[0, 0, 0]);
    assert_eq!(refusal(&bytes), "3 trailing bytes");
    let m = refusal(b"not a checkpoint, but long enough");
    assert!(m.contains("bad magic"), "{m}");
}

#[test]
fn altered_bytes_never_panic() {
    let bytes = saved();
    // The head of the state: parameters, control, cell and the first length prefixes.
    for k in 12..bytes.len().min(1024) {
        for x in [0xff, 0x80, 0x01] {
            let mut b = bytes.clone();
            b[k] ^= x;
            let _ = Engine::restore(&b);
        }
    }
}
