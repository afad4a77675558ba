//! Scene settings of the acceleration: parsing, defaults, validation and building.

#![allow(clippy::unwrap_used)] // in tests a failed unwrap is a failed test

use std::num::NonZeroUsize;

use coupler::acceleration::{build, AccelerationConfig, DataLayout, FilterConfig, PreconditionerConfig, RestartConfig};

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Coupling {
    acceleration: AccelerationConfig,
}

fn nz(n: usize) -> NonZeroUsize {
    NonZeroUsize::new(n).unwrap()
}

fn parse(text: &str) -> Result<AccelerationConfig, toml::de::Error> {
    toml::from_str::<Coupling>(text).map(|c| c.acceleration)
}

#[test]
fn design_sketch_parses() {
    let c = parse(
        r#"acceleration = { kind = "iqn-ils", data = ["displacement"], initial_relaxation = 0.1,
                            max_used_iterations = 100, time_windows_reused = 10,
                            filter = { kind = "qr2", limit = 1e-3 } }"#,
    )
    .unwrap();
    assert_eq!(
        c,
        AccelerationConfig::IqnIls {
            data: vec!["displacement".to_string()],
            initial_relaxation: 0.1,
            enforce_initial_relaxation: false,
            max_used_iterations: nz(100),
            time_windows_reused: 10,
            filter: FilterConfig::Qr2 { limit: 1e-3 },
            preconditioner: PreconditionerConfig::ResidualSum { update_on_threshold: true, freeze_after: None },
        }
    );
    assert!(c.validate().is_ok());
    assert_eq!(c.label(), "iqn-ils(M=100, R=10, qr2 1e-3)");
}

#[test]
fn defaults_follow_precice() {
    let c = parse(r#"acceleration = { kind = "iqn-ils", data = ["d"] }"#).unwrap();
    let AccelerationConfig::IqnIls {
        initial_relaxation,
        max_used_iterations,
        time_windows_reused,
        filter,
        preconditioner,
        ..
    } = c
    else {
        panic!("{c:?}")
    };
    assert_eq!((initial_relaxation, max_used_iterations, time_windows_reused), (0.1, nz(100), 10));
    // preCICE 3.2+: QR3 with 1e-2
    assert_eq!(filter, FilterConfig::Qr3 { limit: 1e-2 });
    assert_eq!(preconditioner, PreconditionerConfig::ResidualSum { update_on_threshold: true, freeze_after: None });
    // IQN-IMVJ's own defaults (preCICE's configuration reference): 20 columns, no reused
    // windows, RS-SVD restart every 8 windows with truncation 1e-4
    let AccelerationConfig::IqnImvj(m) = parse(r#"acceleration = { kind = "iqn-imvj", data = ["d"] }"#).unwrap() else {
        panic!("iqn-imvj")
    };
    assert_eq!((m.initial_relaxation, m.max_used_iterations, m.time_windows_reused), (0.1, nz(20), 0));
    assert_eq!(m.filter, FilterConfig::Qr3 { limit: 1e-2 });
    assert_eq!(m.restart, RestartConfig::Svd { chunk_size: nz(8), truncation: 1e-4 });
    let a = parse(r#"acceleration = { kind = "aitken" }"#).unwrap();
    assert!(matches!(a, AccelerationConfig::Aitken { initial_relaxation, .. } if initial_relaxation == 0.5));
    assert_eq!(parse(r#"acceleration = { kind = "none" }"#).unwrap(), AccelerationConfig::None);
    let p = parse(
        r#"acceleration = { kind = "iqn-ils", data = ["d"], preconditioner = { kind = "value", freeze_after = 3 } }"#,
    );
    assert!(matches!(
        p.unwrap(),
        AccelerationConfig::IqnIls { preconditioner: PreconditionerConfig::Value { freeze_after: Some(n3) }, .. } if n3.get() == 3
    ));
}

#[test]
fn unknown_keys_and_kinds_are_rejected() {
    for text in [
        r#"acceleration = { kind = "iqn-ils", data = ["d"], max_used_iteration = 10 }"#,
        r#"acceleration = { kind = "iqn-mvj", data = ["d"] }"#,
        r#"acceleration = { kind = "iqn-imvj", data = ["d"], restart = { kind = "rs-svd", chunks = 4 } }"#,
        r#"acceleration = { kind = "constant" }"#,
        r#"acceleration = { kind = "constant", relaxation = 0.5, data = ["d"] }"#,
        r#"acceleration = { kind = "iqn-ils", data = ["d"], filter = { kind = "qr2", limt = 1e-3 } }"#,
        r#"acceleration = { kind = "iqn-ils", data = ["d"], preconditioner = { kind = "residual-sum", freeze = 2 } }"#,
    ] {
        assert!(parse(text).is_err(), "accepted: {text}");
    }
}

#[test]
fn validation_names_the_key_and_the_allowed_range() {
    let cases = [
        (r#"acceleration = { kind = "constant", relaxation = 0.0 }"#, "relaxation", "(0, 2]"),
        (r#"acceleration = { kind = "constant", relaxation = 2.5 }"#, "relaxation", "(0, 2]"),
        (r#"acceleration = { kind = "aitken", initial_relaxation = 1.5 }"#, "initial_relaxation", "(0, 1]"),
        (r#"acceleration = { kind = "iqn-ils", data = [] }"#, "data", "at least one"),
        (r#"acceleration = { kind = "iqn-ils", data = ["d", "d"] }"#, "data[1]", "once"),
        (
            r#"acceleration = { kind = "iqn-ils", data = ["d"], filter = { kind = "qr1", limit = 1.0 } }"#,
            "filter.limit",
            "(0, 1)",
        ),
        (
            r#"acceleration = { kind = "iqn-ils", data = ["d"], preconditioner = { kind = "constant", scaling = { d = -1.0 } } }"#,
            "preconditioner.scaling.d",
            "positive",
        ),
    ];
    for (text, key, allowed) in cases {
        let err = parse(text).unwrap().validate().unwrap_err();
        assert_eq!(err.key, key, "{text}");
        assert!(err.allowed.contains(allowed), "{text}: {err}");
    }
}

#[test]
fn build_checks_field_names_against_the_layout() {
    let layout = DataLayout::new().with_block("displacement", 4, false).with_block("velocity", 4, false);
    let bad = parse(r#"acceleration = { kind = "iqn-ils", data = ["displacment"] }"#).unwrap();
    let err = build(&bad, layout.clone()).err().expect("unknown field");
    assert_eq!(err.key, "data[0]");
    assert!(err.allowed.contains("\"displacement\"") && err.allowed.contains("\"velocity\""), "{err}");

    let scaling = parse(
        r#"acceleration = { kind = "iqn-ils", data = ["displacement"], preconditioner = { kind = "constant", scaling = { velocity = 2.0 } } }"#,
    )
    .unwrap();
    assert_eq!(build(&scaling, layout.clone()).err().expect("secondary field").key, "preconditioner.scaling.velocity");

    let invalid = parse(r#"acceleration = { kind = "constant", relaxation = 3.0 }"#).unwrap();
    assert_eq!(build(&invalid, layout.clone()).err().expect("validated").key, "relaxation");

    let good = parse(r#"acceleration = { kind = "iqn-ils", data = ["displacement"] }"#).unwrap();
    assert!(build(&good, layout).is_ok());
}
