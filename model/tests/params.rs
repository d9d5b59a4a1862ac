//! Parameter files: the shipped default equals the reference set, and every
//! bad file is refused with a message that names the key (or the line).

use model::{ParamError, Params};

/// The project's default configuration, a verbatim copy of spec/params.toml.
const DEPLOYED: &str = include_str!("../../deploy/params.toml");

/// The 1-based line of DEPLOYED on which `needle` is written.
fn deployed_line_of(needle: &str) -> usize {
    1 + DEPLOYED[..DEPLOYED.find(needle).unwrap()]
        .matches('\n')
        .count()
}

/// The tables of other owners (control's limits, the studies' grid) are
/// read by them; the physics leaves them alone, whatever they hold.
#[test]
fn the_tables_of_other_owners_are_left_to_them() {
    let text = DEPLOYED.replacen("hops = 10", "hops = 0", 1).replacen(
        "actuator_max = 1500.0",
        "actuator_max = -1.0",
        1,
    );
    assert_eq!(
        Params::from_toml_str(&text, "p.toml").unwrap(),
        Params::default()
    );
    let err = Params::from_toml_str("[controls]\nzoh = 0.01\n", "typo.toml").unwrap_err();
    assert!(err.to_string().contains("controls"), "{err}");
}

#[test]
fn deployed_params_file_is_exactly_the_default() {
    let parsed = Params::from_toml_str(DEPLOYED, "deploy/params.toml").unwrap();
    assert_eq!(parsed, Params::default());
}

#[test]
fn default_params_are_valid_and_survive_a_toml_round_trip() {
    let params = Params::default();
    params.validate().unwrap();
    let text = params.to_toml_string();
    assert_eq!(Params::from_toml_str(&text, "round-trip").unwrap(), params);
}

#[test]
fn an_empty_file_means_the_defaults() {
    assert_eq!(
        Params::from_toml_str("", "empty").unwrap(),
        Params::default()
    );
}

#[test]
fn a_partial_file_overrides_only_what_it_names() {
    let params = Params::from_toml_str("[body]\nmass = 40.0\n", "partial").unwrap();
    assert_eq!(params.body.mass_kg, 40.0);
    assert_eq!(params.muscle, Params::default().muscle);
}

/// Replaces one `key = value` line of the deployed file and returns the error.
fn error_with(key_line: &str, replacement: &str) -> String {
    assert!(DEPLOYED.contains(key_line), "no line {key_line:?}");
    let text = DEPLOYED.replacen(key_line, replacement, 1);
    match Params::from_toml_str(&text, "edited.toml") {
        Ok(_) => panic!("{replacement:?} was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_values_are_rejected_naming_the_key() {
    let cases = [
        ("mass = 35.0", "mass = -35.0", "body.mass"),
        ("mass = 35.0", "mass = nan", "body.mass"),
        (
            "max_isometric_force = 4000.0",
            "max_isometric_force = 0.0",
            "muscle.max_isometric_force",
        ),
        ("damping = 0.1", "damping = -0.1", "muscle.damping"),
        (
            "pennation_at_optimal_deg = 20.84",
            "pennation_at_optimal_deg = 95.0",
            "muscle.pennation_at_optimal_deg",
        ),
        (
            "toe_strain = 0.0123",
            "toe_strain = 0.5",
            "muscle.tendon.toe_strain",
        ),
        (
            "lever_ratio = 0.3333333333333333",
            "lever_ratio = 3.0",
            "body.lever_ratio",
        ),
        ("dt = 0.00025", "dt = 0.01", "integration.dt"),
        (
            "tau_deactivation = 0.015",
            "tau_deactivation = 0.0",
            "activation.tau_deactivation",
        ),
    ];
    for (line, replacement, key) in cases {
        let message = error_with(line, replacement);
        assert!(
            message.contains(key),
            "{replacement:?}: {message:?} does not name {key}"
        );
    }
}

#[test]
fn an_out_of_range_value_names_the_file_and_the_line() {
    let text = DEPLOYED.replacen("dt = 0.00025", "dt = 0.01", 1);
    let line = deployed_line_of("dt = 0.00025");
    let message = Params::from_toml_str(&text, "p.toml")
        .unwrap_err()
        .to_string();
    assert!(
        message.starts_with(&format!(
            "parameter file p.toml, line {line}: `integration.dt`"
        )),
        "{message}"
    );
}

#[test]
fn key_lines_follow_tables_and_dotted_keys() {
    let text = "[muscle]\nmax_isometric_force = 1.0\n\n[muscle.tendon]\ntoe_strain = 0.5\n[body]\nmass = 3\n";
    assert_eq!(
        model::params::key_line(text, "muscle.tendon.toe_strain"),
        Some(5)
    );
    assert_eq!(model::params::key_line(text, "body.mass"), Some(7));
    assert_eq!(
        model::params::key_line(text, "muscle.max_isometric_force"),
        Some(2)
    );
    assert_eq!(model::params::key_line(text, "body.lever_ratio"), None);
    assert_eq!(model::params::key_line("not toml [", "body.mass"), None);
}

#[test]
fn zero_damping_is_refused_because_the_undamped_plant_diverges_from_rest() {
    let text = DEPLOYED.replacen("damping = 0.1", "damping = 0.0", 1);
    let e = Params::from_toml_str(&text, "undamped")
        .unwrap_err()
        .to_string();
    assert!(e.contains("muscle.damping"), "{e}");
}

#[test]
fn a_parse_error_names_the_file_and_the_line() {
    let text = DEPLOYED.replacen("mass = 35.0", "mass = 35.0.0", 1);
    let line = deployed_line_of("mass = 35.0");
    let err = Params::from_toml_str(&text, "broken.toml").unwrap_err();
    assert!(matches!(err, ParamError::Parse { .. }), "{err:?}");
    let message = err.to_string();
    assert!(message.contains("broken.toml"), "{message}");
    assert!(message.contains(&format!("line {line}")), "{message}");
}

#[test]
fn an_unknown_key_is_refused_by_name() {
    let err = Params::from_toml_str("[body]\nmas = 35.0\n", "typo.toml").unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("mas") && message.contains("line 2"),
        "{message}"
    );
}

#[test]
fn a_wrong_type_is_refused_naming_the_line() {
    let err = Params::from_toml_str("[body]\nmass = \"heavy\"\n", "type.toml").unwrap_err();
    assert!(err.to_string().contains("line 2"), "{err}");
}
