//! Sizes given by a caller are checked against `limits::MAX_VALUES` before
//! anything is allocated: a request too large is an error naming the size,
//! never an allocation failure (an abort) or an overflow (a panic).

use phasemp_core::basis::{self, BasisError, GaussianBasis};
use phasemp_core::cmaes::{CmaesError, CmaesSettings};
use phasemp_core::limits::{self, LimitError, MAX_VALUES};
use phasemp_core::phase::{self, PhaseCache, PhaseError};
use phasemp_core::rwr::{Rwr, RwrError, RwrSettings};

#[test]
fn the_product_is_counted_exactly_up_to_the_limit_and_overflow_is_refused() {
    assert_eq!(limits::check("x", &[]), Ok(1));
    assert_eq!(limits::check("x", &[("a", MAX_VALUES)]), Ok(MAX_VALUES));
    assert_eq!(limits::check("x", &[("a", 1 << 14), ("b", 1 << 14)]), Ok(MAX_VALUES));
    assert_eq!(limits::check("x", &[("a", 0), ("b", usize::MAX)]), Ok(0));
    let over = limits::check("x", &[("a", MAX_VALUES + 1)]).unwrap_err();
    assert_eq!(over.values, Some(MAX_VALUES + 1));
    let e = limits::check("the thing", &[("a", 1 << 32), ("b", 1 << 32)]).unwrap_err();
    assert_eq!(e.values, None, "2^64 overflows a usize");
    assert_eq!(e.sizes, [("a".to_string(), 1 << 32), ("b".to_string(), 1 << 32)]);
    let message = e.to_string();
    for part in ["the thing", "a = 4294967296 times b = 4294967296", &MAX_VALUES.to_string()] {
        assert!(message.contains(part), "{part:?} not in {message:?}");
    }
}

/// The `LimitError` inside a basis error, if it is one.
fn basis_limit(e: BasisError) -> LimitError {
    match e {
        BasisError::TooLarge(limit) => limit,
        other => panic!("expected a limit error, got {other}"),
    }
}

fn phase_limit(e: PhaseError) -> LimitError {
    match e {
        PhaseError::Basis(b) => basis_limit(b),
        other => panic!("expected a limit error, got {other}"),
    }
}

/// The size named `name` in `e`.
fn size(e: &LimitError, name: &str) -> usize {
    e.sizes.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("{name} not in {e}")).1
}

#[test]
fn phases_and_bases_of_too_many_values_are_errors_naming_t_n_or_m() {
    let e = phase_limit(phase::uniform_phase(1 << 40).unwrap_err());
    assert_eq!(size(&e, "T"), 1 << 40);
    for t in [10_000_000_000, 1 << 63, usize::MAX] {
        let e = phase_limit(phase::phase(&[1.0, 1.0], t, 0.01, 1.0).unwrap_err());
        assert_eq!(size(&e, "T"), t);
        let e = phase_limit(phase::phase_rate(&[1.0, 1.0], t, 1.0).unwrap_err());
        assert_eq!(size(&e, "T"), t);
        assert_eq!(size(&phase_limit(PhaseCache::new(2, 1.0, 0).phase(&[1.0, 1.0], t).unwrap_err()), "T"), t);
    }
    let e = basis_limit(basis::phase_rate_basis(1_000_000_000, 9, 1.0).unwrap_err());
    assert_eq!((size(&e, "T"), size(&e, "m")), (1_000_000_000, 9));
    assert_eq!(size(&basis_limit(basis::phase_rate_basis(10, 1 << 30, 1.0).unwrap_err()), "m"), 1 << 30);
    assert_eq!(size(&basis_limit(basis::shape_basis(&[0.0, 50.0], 1 << 30, 1.0).unwrap_err()), "n"), 1 << 30);
    // No points still allocates the row of `n` values.
    assert_eq!(size(&basis_limit(basis::shape_basis(&[], 1 << 30, 1.0).unwrap_err()), "n"), 1 << 30);
    let wide = GaussianBasis::shape(1 << 30, 1.0).unwrap();
    assert!(matches!(wide.matrix(&[1.0]), Err(BasisError::TooLarge(_))));
}

#[test]
fn sizes_within_the_limit_compute_as_before() {
    // The largest phase-rate basis of the shipped modes: T = 20 T0 = 10000, M = 9.
    let phi = basis::phase_rate_basis(10_000, 9, 1.0).unwrap();
    assert_eq!(phi.shape(), (9_999, 9));
    assert_eq!(phase::uniform_phase(3).unwrap(), [0.0, 50.0, 100.0]);
}

#[test]
fn optimizers_too_large_to_hold_are_refused_by_their_settings_and_their_saved_state() {
    let too_many_samples = RwrSettings::new(vec![0.0; 3], vec![1.0; 3], 1 << 30, 1).check().unwrap_err();
    let RwrError::TooLarge(e) = too_many_samples else { panic!("{too_many_samples}") };
    assert_eq!((size(&e, "samples"), size(&e, "parameters")), (1 << 30, 3));
    let too_many_parameters = RwrSettings::new(vec![0.0; 1 << 20], vec![1.0; 1 << 20], 2, 1).check();
    assert!(matches!(too_many_parameters, Err(RwrError::TooLarge(_))));
    let cmaes = CmaesSettings::new(vec![0.0; 1 << 20], vec![1.0; 1 << 20], 10, 1).check().unwrap_err();
    let CmaesError::Rwr(RwrError::TooLarge(e)) = cmaes else { panic!("{cmaes}") };
    assert_eq!(size(&e, "parameters"), 1 << 20);
    // A saved state that asks for a billion samples an iteration.
    let mut state: serde_json::Value =
        serde_json::from_str(&RwrSettings::new(vec![0.0; 3], vec![1.0; 3], 5, 1).check().unwrap().to_json())
            .unwrap();
    state["samples"] = 1_000_000_000.into();
    let e = Rwr::from_json(&state.to_string()).unwrap_err();
    assert!(e.to_string().contains("samples = 1000000000"), "{e}");
    assert!(e.to_string().contains(&MAX_VALUES.to_string()), "{e}");
}
