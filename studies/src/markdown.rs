//! The Markdown of the studies' reports.

use std::fmt::Write;

/// Starts a table: the header row of `columns` and its rule.
pub fn table_header(md: &mut String, columns: &[&str]) {
    let _ = writeln!(md, "| {} |", columns.join(" | "));
    let _ = writeln!(md, "|{}", "---|".repeat(columns.len()));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_header_has_one_rule_cell_per_column() {
        let mut md = String::new();
        table_header(&mut md, &["d", "max [N]"]);
        assert_eq!(md, "| d | max [N] |\n|---|---|\n");
    }
}
