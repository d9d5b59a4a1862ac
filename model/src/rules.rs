//! Rules a configured number must meet, written as one table per section so
//! that a new key is one line in one place. Every rule also requires the
//! number to be finite: NaN and infinity never pass a range.

/// One rule on one value, already evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rule {
    /// The key as written inside its table (e.g. `actuator_max`, `passive.k_pe`).
    pub key: &'static str,
    pub value: f64,
    pub ok: bool,
    /// What the value must be, for the message.
    pub rule: &'static str,
}

impl Rule {
    /// Whether the value is finite and meets the rule.
    pub fn holds(&self) -> bool {
        self.value.is_finite() && self.ok
    }
}

/// A rule that depends on the value itself or on other values.
pub fn relation(key: &'static str, value: f64, ok: bool, rule: &'static str) -> Rule {
    Rule {
        key,
        value,
        ok,
        rule,
    }
}

/// value > 0.
pub fn positive(key: &'static str, value: f64) -> Rule {
    relation(key, value, value > 0.0, "must be a finite number > 0")
}

/// value ≥ 0.
pub fn non_negative(key: &'static str, value: f64) -> Rule {
    relation(key, value, value >= 0.0, "must be a finite number >= 0")
}

/// lo ≤ value ≤ hi; `rule` states the range in the key's unit.
pub fn within(key: &'static str, value: f64, lo: f64, hi: f64, rule: &'static str) -> Rule {
    relation(key, value, (lo..=hi).contains(&value), rule)
}

/// A whole number in lo..=hi.
pub fn count_within(key: &'static str, value: u64, lo: u64, hi: u64, rule: &'static str) -> Rule {
    relation(key, value as f64, (lo..=hi).contains(&value), rule)
}

/// The first rule of the table that does not hold.
pub fn first_broken(rules: &[Rule]) -> Option<Rule> {
    rules.iter().find(|r| !r.holds()).copied()
}

/// A rule that does not hold, with the table its key is written in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Broken {
    /// The table's dotted prefix, e.g. `control.` or `limits.`; empty at the top.
    pub table: &'static str,
    pub rule: Rule,
}

impl Broken {
    /// The key as written in the file, below the caller's own tables.
    pub fn key(&self) -> String {
        format!("{}{}", self.table, self.rule.key)
    }
}

/// Every rule of these tables that does not hold, in table order.
pub fn broken(tables: &[(&'static str, &[Rule])]) -> Vec<Broken> {
    tables
        .iter()
        .flat_map(|(table, rules)| {
            rules
                .iter()
                .filter(|r| !r.holds())
                .map(|&rule| Broken { table, rule })
        })
        .collect()
}

/// The broken rule to report: the first whose key the file sets (a relation
/// between two keys breaks on both, and the one the user wrote is the one to
/// name), else the first.
pub fn to_report(broken: &[Broken], set_in_file: impl Fn(&str) -> bool) -> Option<Broken> {
    broken
        .iter()
        .find(|b| set_in_file(&b.key()))
        .or(broken.first())
        .copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_and_infinity_break_every_rule() {
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(!relation("k", v, true, "r").holds());
            assert!(!within("k", v, f64::MIN, f64::MAX, "r").holds());
        }
        assert!(positive("k", 1e-9).holds());
        assert!(!positive("k", 0.0).holds());
        assert!(non_negative("k", 0.0).holds());
        assert!(!count_within("k", 0, 1, 3, "r").holds());
    }

    #[test]
    fn the_first_broken_rule_is_named() {
        let rules = [positive("a", 1.0), positive("b", -1.0), positive("c", -2.0)];
        assert_eq!(first_broken(&rules).map(|r| r.key), Some("b"));
        assert_eq!(first_broken(&rules[..1]), None);
        let all = broken(&[("t.", &rules)]);
        assert_eq!(all.len(), 2);
        assert_eq!(
            to_report(&all, |k| k == "t.c").map(|b| b.key()),
            Some("t.c".into())
        );
        assert_eq!(
            to_report(&all, |_| false).map(|b| b.key()),
            Some("t.b".into())
        );
    }
}
