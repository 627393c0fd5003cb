//! The extreme suite on the CPU: no NaN, Inf or negative value anywhere, and
//! errors against the closed forms within stated bounds.

use oit::stability::{run_case, CASES};
use oit::{Backend, OpacityModel, Strategy};

const STRATEGIES: [Strategy; 4] = [
    Strategy::ABuffer,
    Strategy::PainterTriangle,
    Strategy::PainterObject,
    Strategy::Auto,
];

fn bound(case: &str) -> f64 {
    if case.starts_with("deep") {
        // 4096 f32 compositing steps, each rounding once: 4096 ulps of 1.
        4096.0 * f32::EPSILON as f64
    } else if case.starts_with("coplanar:ulps") {
        // Layers a few ulps apart in view depth project to the same f32 depth:
        // the tie-break then orders them by primitive id, which is the wrong
        // order here by construction. The error is the depth precision, and
        // is at most the difference of two orders of 4 layers: below 1.
        1.0
    } else {
        // A handful of layers: a few ulps of values in [0, 1], plus the
        // f32 transmittance of tau = 1e-8 rounding to 1 (the alpha channel
        // then loses 4 layers * 1e-8).
        1e-7
    }
}

#[test]
fn extreme_cases_are_finite_and_close_to_closed_form() {
    for case in CASES {
        for strategy in STRATEGIES {
            for model in OpacityModel::ALL {
                let r = run_case(case, strategy, Backend::Cpu, model, (4, 4)).unwrap();
                assert!(r.error.is_none(), "{case} {strategy}: {:?}", r.error);
                assert_eq!(r.non_finite + r.negative + r.above_one_alpha, 0, "{r:?}");
                if let Some(e) = r.max_abs_error {
                    assert!(
                        e <= bound(case),
                        "{case} {} {}: {e} > {}",
                        r.strategy,
                        model.name(),
                        bound(case)
                    );
                }
            }
        }
    }
}

#[test]
fn peeling_thousands_of_layers_matches_the_abuffer() {
    // Peeling is layers x geometry: 1024 layers keep the test short.
    let case = "deep:layers=1024,alpha=0.0078125";
    let a = run_case(
        case,
        Strategy::ABuffer,
        Backend::Cpu,
        OpacityModel::Exact,
        (2, 2),
    )
    .unwrap();
    let p = run_case(
        case,
        Strategy::Peel { max_layers: None },
        Backend::Cpu,
        OpacityModel::Exact,
        (2, 2),
    )
    .unwrap();
    assert_eq!(
        a.max_abs_error, p.max_abs_error,
        "peel and the A-buffer composite the same sequence"
    );
    // 1024 compositing steps: 1024 ulps of 1.
    assert!(a.max_abs_error.unwrap() <= 1024.0 * f32::EPSILON as f64);
}

#[test]
fn coincident_layers_tie_identically_in_every_exact_strategy() {
    let a = run_case(
        "coplanar",
        Strategy::ABuffer,
        Backend::Cpu,
        OpacityModel::Exact,
        (4, 4),
    )
    .unwrap();
    let p = run_case(
        "coplanar",
        Strategy::Peel { max_layers: None },
        Backend::Cpu,
        OpacityModel::Exact,
        (4, 4),
    )
    .unwrap();
    assert_eq!(a.max_abs_error, p.max_abs_error);
    // Exactly coincident: the closed form's tie rule (submission order) is the renderers'.
    assert!(a.max_abs_error.unwrap() < 1e-6);
}
