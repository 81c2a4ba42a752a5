//! Measurement tables from CSV: a header row naming the columns, one record per line. Bad
//! rows are reported with their line number and column, never skipped silently.

use crate::engine::{EngineError, Result};

/// Reads the named columns (matched case-insensitively, in any order; other columns are
/// ignored) as finite numbers. `source` names the input in errors (e.g. the file name).
pub fn read_columns(text: &str, wanted: &[&str], source: &str) -> Result<Vec<Vec<f64>>> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(text.as_bytes());
    let headers = rdr
        .headers()
        .map_err(|e| {
            EngineError::invalid(source, format!("line 1: cannot read the header row: {e}"))
        })?
        .clone();
    let mut idx = Vec::with_capacity(wanted.len());
    for w in wanted {
        let i = headers
            .iter()
            .position(|h| h.eq_ignore_ascii_case(w))
            .ok_or_else(|| {
                EngineError::invalid(
                    source,
                    format!(
                        "line 1: the header has no column {w:?} (it has {:?})",
                        headers.iter().collect::<Vec<_>>()
                    ),
                )
            })?;
        idx.push(i);
    }
    let mut cols = vec![Vec::new(); wanted.len()];
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            EngineError::invalid(source, format!("line {line}: {e}"))
        })?;
        let line = rec.position().map_or(0, |p| p.line());
        for (c, &i) in idx.iter().enumerate() {
            let cell = rec.get(i).unwrap_or("");
            let v: f64 = cell.parse().map_err(|_| {
                EngineError::invalid(
                    source,
                    format!(
                        "line {line}: column {:?}: {cell:?} is not a number",
                        wanted[c]
                    ),
                )
            })?;
            if !v.is_finite() {
                return Err(EngineError::invalid(
                    source,
                    format!(
                        "line {line}: column {:?}: {cell:?} is not finite",
                        wanted[c]
                    ),
                ));
            }
            cols[c].push(v);
        }
    }
    if cols[0].is_empty() {
        return Err(EngineError::invalid(
            source,
            "has a header but no data rows",
        ));
    }
    Ok(cols)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_named_columns_in_any_order() {
        let t = "displacement_m, load_n ,note\n1e-6,100,a\n2e-6,200,b\n";
        let c = read_columns(t, &["load_n", "displacement_m"], "f.csv").unwrap();
        assert_eq!(c[0], vec![100.0, 200.0]);
        assert_eq!(c[1], vec![1e-6, 2e-6]);
    }

    #[test]
    fn bad_rows_name_their_line() {
        let t = "load_n,displacement_m\n100,1e-6\n200,abc\n";
        let e = read_columns(t, &["load_n", "displacement_m"], "f.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3") && e.contains("displacement_m"), "{e}");
        let t = "load_n,displacement_m\n100,1e-6,7\n";
        let e = read_columns(t, &["load_n", "displacement_m"], "f.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2"), "{e}");
        let e = read_columns("a,b\n1,2\n", &["load_n"], "f.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no column"), "{e}");
        let e = read_columns("load_n\nNaN\n", &["load_n"], "f.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("not finite"), "{e}");
        assert!(read_columns("load_n\n", &["load_n"], "f.csv").is_err());
    }
}
