//! The trajectory readers on hostile input: random bytes, and valid CSV and
//! MCAP files with bytes flipped, cut or inserted. Every read returns, never
//! panics, and what it accepts is a well-formed trajectory: names as many
//! as columns, times as many as rows and strictly increasing, every
//! position finite. (A bounded number of cases, so it runs in `cargo test`.)

use nalgebra::DMatrix;
use phasemp_experiment::formats;
use phasemp_experiment::trajectory::Trajectory;
use proptest::prelude::*;

fn valid(ext: &str) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(format!("t.{ext}"));
    let q = DMatrix::from_fn(40, 3, |i, j| (i as f64 * 0.1 + j as f64).sin());
    let t = Trajectory::at_rate(vec!["a".into(), "b".into(), "c".into()], q, 100.0);
    formats::write(&path, "/joint_states", &t).unwrap();
    std::fs::read(&path).unwrap()
}

/// Reads `bytes` as a file with extension `ext`; checks what is accepted.
fn read_checked(bytes: &[u8], ext: &str) -> Result<(), TestCaseError> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(format!("x.{ext}"));
    std::fs::write(&path, bytes).unwrap();
    let result = std::panic::catch_unwind(|| formats::read(&path, "/joint_states"));
    let Ok(result) = result else { return Err(TestCaseError::fail("the reader panicked")) };
    if let Ok(t) = result {
        prop_assert_eq!(t.names.len(), t.positions.ncols());
        prop_assert_eq!(t.times.len(), t.positions.nrows());
        prop_assert!(t.times.windows(2).all(|w| w[0] < w[1]), "times not increasing: {:?}", t.times);
        prop_assert!(t.positions.iter().all(|x| x.is_finite()));
        prop_assert!(t.names.iter().all(|n| !n.is_empty()));
    }
    Ok(())
}

/// A valid file with `edits` applied: (position fraction, kind, byte).
fn mutated(mut bytes: Vec<u8>, edits: &[(f64, u8, u8)]) -> Vec<u8> {
    for &(at, kind, byte) in edits {
        if bytes.is_empty() {
            break;
        }
        let i = ((at * bytes.len() as f64) as usize).min(bytes.len() - 1);
        match kind % 3 {
            0 => bytes[i] = byte,
            1 => bytes.truncate(i),
            _ => bytes.insert(i, byte),
        }
    }
    bytes
}

proptest! {
    // A fixed seed: the same cases every run (a failure reproduces).
    #![proptest_config(ProptestConfig {
        cases: 300,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_216),
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_bytes_are_refused_or_read_well(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        read_checked(&bytes, "csv")?;
        read_checked(&bytes, "mcap")?;
    }

    #[test]
    fn mutated_csv_is_refused_or_read_well(edits in proptest::collection::vec((0.0..1.0f64, any::<u8>(), any::<u8>()), 1..6)) {
        read_checked(&mutated(valid("csv"), &edits), "csv")?;
    }

    #[test]
    fn mutated_mcap_is_refused_or_read_well(edits in proptest::collection::vec((0.0..1.0f64, any::<u8>(), any::<u8>()), 1..6)) {
        read_checked(&mutated(valid("mcap"), &edits), "mcap")?;
    }

    #[test]
    fn csv_text_edits_are_refused_or_read_well(
        edits in proptest::collection::vec((0.0..1.0f64, 0u8..3, prop::sample::select(b",\n-.e0123456789naNINF \"".to_vec())), 1..6)
    ) {
        read_checked(&mutated(valid("csv"), &edits), "csv")?;
    }
}
