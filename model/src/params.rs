//! The physics of the hopping plant: muscle, activation, body, integration.
//!
//! One source of truth: `Params::default()` equals the physical tables of the
//! reference parameter set (the numbers of MODEL.md); a TOML file of the same
//! shape only overrides what it names. The file also holds tables of other
//! owners, each read by its owner from the same text with [`parse_placed`]
//! and [`check_placed`]: `[control]` (control's limits) and `[excitation]`
//! (the studies' grid). Field names carry their unit, the TOML keys keep the
//! reference file's spelling.

use serde::{Deserialize, Serialize};

use crate::rules::{Broken, Rule, broken, positive, relation, to_report, within};

/// Everything that can be wrong with a parameter file.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// Not TOML, a wrong type or an unknown key, placed in the file.
    #[error("parameter file {path}, line {line}: `{key}`: {message}")]
    Parse {
        path: String,
        line: usize,
        key: String,
        message: String,
    },
    #[error("parameter `{key}` = {value}: {rule}")]
    Invalid {
        key: String,
        value: f64,
        rule: &'static str,
    },
    /// An out-of-range value, placed in the file it came from.
    #[error("parameter file {path}{}: `{key}` = {value}: {rule}", at_line(*.line))]
    InvalidInFile {
        path: String,
        /// Where the key is set; None when the rule failed on a default.
        line: Option<usize>,
        key: String,
        value: f64,
        rule: &'static str,
    },
}

fn at_line(line: Option<usize>) -> String {
    line.map(|l| format!(", line {l}")).unwrap_or_default()
}

impl ParamError {
    fn broken(b: Broken) -> Self {
        ParamError::Invalid {
            key: b.key(),
            value: b.rule.value,
            rule: b.rule.rule,
        }
    }
}

/// The 1-based line where the dotted key `a.b.c` is set in a TOML document,
/// from the parser's spans; None if it is not set (or the text does not parse).
pub fn key_line(text: &str, dotted: &str) -> Option<usize> {
    use toml::de::{DeTable, DeValue};
    let document = DeTable::parse(text).ok()?;
    let mut table = document.get_ref();
    let mut parts = dotted.split('.').peekable();
    while let Some(part) = parts.next() {
        let (_, value) = table.iter().find(|(k, _)| k.get_ref().as_ref() == part)?;
        if parts.peek().is_none() {
            let start = value.span().start.min(text.len());
            return Some(text[..start].matches('\n').count() + 1);
        }
        match value.get_ref() {
            DeValue::Table(t) => table = t,
            _ => return None,
        }
    }
    None
}

/// The 1-based line of byte `offset` of a TOML document and the dotted key
/// written there (`table.key`), or the table alone when the line is a header:
/// where a parse error points.
pub fn error_place(text: &str, offset: usize) -> (usize, String) {
    let offset = floor_char_boundary(text, offset.min(text.len()));
    let line_no = text[..offset].matches('\n').count();
    let mut table = String::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        let h = header(t);
        if let Some(h) = &h {
            table.clone_from(h);
        }
        if i == line_no {
            if h.is_some() {
                return (i + 1, table);
            }
            let key = t.split('=').next().unwrap_or("").trim().trim_matches('"');
            let key = match (table.is_empty(), key.is_empty()) {
                (true, _) => key.to_owned(),
                (false, true) => table.clone(),
                (false, false) => format!("{table}.{key}"),
            };
            return (i + 1, key);
        }
    }
    (line_no + 1, table)
}

fn floor_char_boundary(text: &str, mut i: usize) -> usize {
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// `[a.b]` → `a.b`; anything else → None.
fn header(line: &str) -> Option<String> {
    let l = line.split('#').next()?.trim();
    (l.starts_with('[') && l.ends_with(']'))
        .then(|| l.trim_matches(|c| c == '[' || c == ']').trim().to_owned())
}

/// The physics of the reference parameter set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    pub muscle: MuscleParams,
    pub activation: ActivationParams,
    pub body: BodyParams,
    pub integration: IntegrationParams,
}

/// What the physics reads of a parameter file: its own tables, and the
/// names of the tables other owners read (`[control]`, `[excitation]`).
#[derive(Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
struct ParamFile {
    muscle: MuscleParams,
    activation: ActivationParams,
    body: BodyParams,
    integration: IntegrationParams,
    control: serde::de::IgnoredAny,
    excitation: serde::de::IgnoredAny,
    /// `[controller.actuator]`, which `calibrate` writes and tendond reads.
    controller: serde::de::IgnoredAny,
}

/// A table of a parameter file parsed into `T` (a struct of its owner's
/// tables that ignores the others), a parse error placed in the file.
pub fn parse_placed<T: serde::de::DeserializeOwned>(
    text: &str,
    path: &str,
) -> Result<T, ParamError> {
    toml::from_str(text).map_err(|e| {
        let (line, key) = error_place(text, e.span().map(|s| s.start).unwrap_or(0));
        ParamError::Parse {
            path: path.to_owned(),
            line,
            key,
            message: e.message().trim_end().to_owned(),
        }
    })
}

/// The broken rule to report of a parameter file (keys as written in it),
/// placed on the line that sets it.
pub fn check_placed(text: &str, path: &str, broken: &[Broken]) -> Result<(), ParamError> {
    match to_report(broken, |key| key_line(text, key).is_some()) {
        Some(b) => {
            let key = b.key();
            Err(ParamError::InvalidInFile {
                path: path.to_owned(),
                line: key_line(text, &key),
                key,
                value: b.rule.value,
                rule: b.rule.rule,
            })
        }
        None => Ok(()),
    }
}

/// Lumped triceps surae: a pennated, damped Hill-type muscle in series with an elastic tendon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MuscleParams {
    /// F0, maximum isometric force.
    #[serde(rename = "max_isometric_force")]
    pub max_isometric_force_n: f64,
    /// L_opt, optimal fibre length.
    #[serde(rename = "optimal_fiber_length")]
    pub optimal_fiber_length_m: f64,
    /// L_ts, tendon slack length.
    #[serde(rename = "tendon_slack_length")]
    pub tendon_slack_length_m: f64,
    /// α0, pennation angle at optimal fibre length.
    pub pennation_at_optimal_deg: f64,
    /// V_max in optimal fibre lengths per second.
    #[serde(rename = "max_velocity_per_lopt")]
    pub max_velocity_lopt_per_s: f64,
    /// k1, slope of the linearised force-velocity relation.
    pub fv_slope: f64,
    /// k2, offset of the linearised force-velocity relation.
    pub fv_offset: f64,
    /// b, normalised parallel damping.
    pub damping: f64,
    pub passive: PassiveParams,
    pub tendon: TendonParams,
}

/// Passive force-length curve (exponential).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PassiveParams {
    pub k_pe: f64,
    pub e0: f64,
}

/// Tendon force-strain curve (exponential toe, then linear).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TendonParams {
    /// A_T.
    pub toe_scale: f64,
    /// k_T.
    pub toe_exponent: f64,
    /// ε_toe.
    pub toe_strain: f64,
}

/// First-order activation dynamics (Thelen 2003 form).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActivationParams {
    #[serde(rename = "tau_activation")]
    pub tau_activation_s: f64,
    #[serde(rename = "tau_deactivation")]
    pub tau_deactivation_s: f64,
    /// The paper prints activation slower than deactivation, the reverse of the
    /// usual convention; only the printed order reproduces its force levels, so
    /// it is the default and this switch swaps them.
    pub swap_time_constants: bool,
}

/// The body on the foot lever.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BodyParams {
    /// m, body mass carried by one leg.
    #[serde(rename = "mass")]
    pub mass_kg: f64,
    #[serde(rename = "gravity")]
    pub gravity_mps2: f64,
    /// r = l_in / l_out, inverse mechanical advantage of the foot lever.
    pub lever_ratio: f64,
    /// l_in, only used to convert actuator force to ankle torque.
    #[serde(rename = "achilles_moment_arm")]
    pub achilles_moment_arm_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IntegrationParams {
    /// Fixed RK4 step.
    #[serde(rename = "dt")]
    pub dt_s: f64,
}

impl Default for MuscleParams {
    fn default() -> Self {
        Self {
            max_isometric_force_n: 4000.0,
            optimal_fiber_length_m: 0.0546,
            tendon_slack_length_m: 0.2937,
            pennation_at_optimal_deg: 20.84,
            max_velocity_lopt_per_s: 10.0,
            fv_slope: 2.2,
            fv_offset: 1.0,
            damping: 0.1,
            passive: PassiveParams::default(),
            tendon: TendonParams::default(),
        }
    }
}

impl Default for PassiveParams {
    fn default() -> Self {
        Self {
            k_pe: 3.4,
            e0: 0.48,
        }
    }
}

impl Default for TendonParams {
    fn default() -> Self {
        Self {
            toe_scale: 0.05821,
            toe_exponent: 129.0,
            toe_strain: 0.0123,
        }
    }
}

impl Default for ActivationParams {
    fn default() -> Self {
        Self {
            tau_activation_s: 0.091,
            tau_deactivation_s: 0.015,
            swap_time_constants: false,
        }
    }
}

impl Default for BodyParams {
    fn default() -> Self {
        Self {
            mass_kg: 35.0,
            gravity_mps2: 9.81,
            lever_ratio: 1.0 / 3.0,
            achilles_moment_arm_m: 0.045,
        }
    }
}

impl Default for IntegrationParams {
    fn default() -> Self {
        Self { dt_s: 0.00025 }
    }
}

impl Params {
    /// Parses a TOML document of the reference file's shape and validates it.
    pub fn from_toml_str(text: &str, path: &str) -> Result<Self, ParamError> {
        let file: ParamFile = parse_placed(text, path)?;
        let params = Params {
            muscle: file.muscle,
            activation: file.activation,
            body: file.body,
            integration: file.integration,
        };
        check_placed(text, path, &params.broken_rules())?;
        if crate::Model::new(&params).diverges_at_s().is_some() {
            return Err(ParamError::InvalidInFile {
                path: path.to_owned(),
                line: key_line(text, "integration.dt"),
                key: "integration.dt".to_owned(),
                value: params.integration.dt_s,
                rule: "the plant's RK4 step at this dt turns non-finite within a reference hop \
                       (A = 1, T = 0.4 s, from rest): lower integration.dt, or the tendon's \
                       toe_exponent or the fibres' max_velocity_per_lopt",
            });
        }
        Ok(params)
    }

    /// The physical tables as TOML.
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    /// A copy with one change, held to exactly the rules of the file key it
    /// changes (a command-line override of a parameter).
    pub fn overridden(&self, change: impl FnOnce(&mut Params)) -> Result<Params, ParamError> {
        let mut changed = self.clone();
        change(&mut changed);
        changed.validate()?;
        Ok(changed)
    }

    /// Checks every number against the range in which the model is defined.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.broken_rules()
            .first()
            .map_or(Ok(()), |&b| Err(ParamError::broken(b)))
    }

    /// Every numeric rule of the file that does not hold.
    pub fn broken_rules(&self) -> Vec<Broken> {
        broken(&[("", &self.model_rules())])
    }

    fn model_rules(&self) -> [Rule; 20] {
        let m = &self.muscle;
        let (a, b, i) = (&self.activation, &self.body, &self.integration);
        [
            positive("muscle.max_isometric_force", m.max_isometric_force_n),
            positive("muscle.optimal_fiber_length", m.optimal_fiber_length_m),
            positive("muscle.tendon_slack_length", m.tendon_slack_length_m),
            relation(
                "muscle.pennation_at_optimal_deg",
                m.pennation_at_optimal_deg,
                (0.0..60.0).contains(&m.pennation_at_optimal_deg),
                "must be in [0, 60) degrees",
            ),
            positive("muscle.max_velocity_per_lopt", m.max_velocity_lopt_per_s),
            positive("muscle.fv_slope", m.fv_slope),
            positive("muscle.fv_offset", m.fv_offset),
            // b = 0, the undamped variant, is singular at zero activation
            // (the fibre velocity is undefined there): the plant of such a
            // file diverges from rest. validate-model builds that variant
            // itself (`Model::with_damping`); a parameter file may not.
            positive("muscle.damping", m.damping),
            positive("muscle.passive.k_pe", m.passive.k_pe),
            positive("muscle.passive.e0", m.passive.e0),
            positive("muscle.tendon.toe_scale", m.tendon.toe_scale),
            positive("muscle.tendon.toe_exponent", m.tendon.toe_exponent),
            relation(
                "muscle.tendon.toe_strain",
                m.tendon.toe_strain,
                m.tendon.toe_strain > 0.0 && m.tendon.toe_strain < 0.2,
                "must be in (0, 0.2) (a tendon strains a few percent)",
            ),
            positive("activation.tau_activation", a.tau_activation_s),
            positive("activation.tau_deactivation", a.tau_deactivation_s),
            within("body.mass", b.mass_kg, 1.0, 500.0, "must be in [1, 500] kg"),
            within(
                "body.gravity",
                b.gravity_mps2,
                0.1,
                100.0,
                "must be in [0.1, 100] m/s²",
            ),
            relation(
                "body.lever_ratio",
                b.lever_ratio,
                b.lever_ratio > 0.0 && b.lever_ratio < 1.0,
                "must be in (0, 1)",
            ),
            positive("body.achilles_moment_arm", b.achilles_moment_arm_m),
            relation(
                "integration.dt",
                i.dt_s,
                i.dt_s >= 1e-6 && i.dt_s <= 0.002,
                "must be in [1e-6, 0.002] s (the fibre dynamics are stiff near zero activation)",
            ),
        ]
    }
}
