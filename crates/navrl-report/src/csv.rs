//! A small reader for `metrics.csv`: RFC 4180 fields (quotes, doubled quotes, CRLF), a header
//! line, and columns typed by their content.
//!
//! A column is **numeric** when its first non-empty cell parses as a number (`true`/`false`
//! read as 1/0, so a `success` column is numeric); a later cell that does not parse is then an
//! error naming the line and column. Empty cells and non-finite numbers are *missing* (NaN):
//! a `loss` column is usually empty until learning starts. Other columns are kept as text and
//! not plotted. The last line may be cut short (a run stopped mid-write): it is dropped with a
//! note rather than failing the report. Cost: one pass, O(file size).

use crate::ReportError;
use std::path::Path;

/// One column of the table.
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// Numbers, one per row; NaN where the cell is empty or not finite.
    Numeric(Vec<f64>),
    /// A text column (not plotted): its cells.
    Text(Vec<String>),
}

/// A parsed `metrics.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names, in file order.
    pub names: Vec<String>,
    /// Columns, parallel to `names`.
    pub columns: Vec<Column>,
    /// Number of data rows.
    pub rows: usize,
    /// Things worth telling the reader (a dropped last line, text columns).
    pub notes: Vec<String>,
}

impl Table {
    /// The numeric column called `name`, if any.
    pub fn numeric(&self, name: &str) -> Option<&[f64]> {
        let i = self.names.iter().position(|n| n == name)?;
        match &self.columns[i] {
            Column::Numeric(v) => Some(v),
            Column::Text(_) => None,
        }
    }
}

/// Calls `each(line, fields, terminated)` for every record of CSV text, with the record's
/// 1-based starting line and whether a newline ended it (only the last one may lack it).
fn records(
    text: &str,
    path: &Path,
    mut each: impl FnMut(usize, &mut Vec<String>, bool) -> Result<(), ReportError>,
) -> Result<(), ReportError> {
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut in_quotes = false;
    let mut line = 1usize;
    let mut start_line = 1usize;
    let mut chars = text.chars().peekable();
    let mut any = false;
    while let Some(c) = chars.next() {
        any = true;
        if in_quotes {
            match c {
                '"' if chars.peek() == Some(&'"') => {
                    chars.next();
                    field.push('"');
                }
                '"' => in_quotes = false,
                '\n' => {
                    line += 1;
                    field.push('\n');
                }
                _ => field.push(c),
            }
            continue;
        }
        match c {
            '"' if field.is_empty() => in_quotes = true,
            ',' => fields.push(std::mem::take(&mut field)),
            '\r' if chars.peek() == Some(&'\n') => {}
            '\n' => {
                fields.push(std::mem::take(&mut field));
                each(start_line, &mut fields, true)?;
                fields.clear();
                line += 1;
                start_line = line;
                any = false;
            }
            _ => field.push(c),
        }
    }
    if in_quotes {
        return Err(ReportError::Csv {
            path: path.to_path_buf(),
            line: start_line,
            message: "unterminated quoted field".into(),
        });
    }
    if any {
        fields.push(field);
        each(start_line, &mut fields, false)?;
    }
    Ok(())
}

fn parse_number(cell: &str) -> Option<f64> {
    let t = cell.trim();
    match t {
        "true" | "True" | "TRUE" => Some(1.0),
        "false" | "False" | "FALSE" => Some(0.0),
        _ => t.parse::<f64>().ok(),
    }
}

/// Splits a column of dash-joined integers with the same count of parts (at least two), as
/// the runner writes one automaton state per goal (`0-2`), into one numeric column per part.
fn split_states(cells: &[String]) -> Option<Vec<Vec<f64>>> {
    let mut parts: Option<Vec<Vec<f64>>> = None;
    for c in cells {
        let c = c.trim();
        if c.is_empty() {
            if let Some(p) = parts.as_mut() {
                for v in p.iter_mut() {
                    v.push(f64::NAN);
                }
            }
            continue;
        }
        let nums: Vec<f64> = c
            .split('-')
            .map(|x| x.parse::<u32>().ok().map(f64::from))
            .collect::<Option<_>>()?;
        let p = parts.get_or_insert_with(|| vec![Vec::new(); nums.len()]);
        if nums.len() != p.len() || nums.len() < 2 {
            return None;
        }
        for (v, x) in p.iter_mut().zip(nums) {
            v.push(x);
        }
    }
    let mut parts = parts?;
    // Empty cells before the first value.
    let n = cells.len();
    for v in &mut parts {
        let missing = n - v.len();
        v.splice(0..0, std::iter::repeat_n(f64::NAN, missing));
    }
    Some(parts)
}

/// A column being read: its type is fixed by its first non-empty cell.
enum Builder {
    /// Only empty cells so far (this many).
    Pending(usize),
    Numeric(Vec<f64>),
    Text(Vec<String>),
}

/// Parses the text of a `metrics.csv` (its `path` is only used in errors). Streams: memory
/// is the parsed columns, not the records.
pub fn parse(text: &str, path: &Path) -> Result<Table, ReportError> {
    let err = |line: usize, message: String| ReportError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut names: Option<Vec<String>> = None;
    let mut cols: Vec<Builder> = Vec::new();
    let mut notes = Vec::new();
    let mut rows = 0usize;
    records(text, path, |line, fields, terminated| {
        // Blank lines carry no data.
        if fields.len() == 1 && fields[0].trim().is_empty() {
            return Ok(());
        }
        let Some(names) = &names else {
            let header: Vec<String> = fields.iter().map(|h| h.trim().to_string()).collect();
            for (i, n) in header.iter().enumerate() {
                if n.is_empty() {
                    return Err(err(line, format!("column {} has an empty name", i + 1)));
                }
                if header[..i].contains(n) {
                    return Err(err(line, format!("duplicate column `{n}`")));
                }
            }
            cols = header.iter().map(|_| Builder::Pending(0)).collect();
            names = Some(header);
            return Ok(());
        };
        if fields.len() != names.len() {
            if !terminated && fields.len() < names.len() {
                notes.push(format!(
                    "{}: the last line ({line}) is incomplete (the run was probably stopped mid-write) and was skipped",
                    path.file_name().map_or_else(|| path.display().to_string(), |f| f.to_string_lossy().into_owned())
                ));
                return Ok(());
            }
            return Err(err(
                line,
                format!(
                    "{} fields, but the header has {}",
                    fields.len(),
                    names.len()
                ),
            ));
        }
        for (c, cell) in fields.drain(..).enumerate() {
            let empty = cell.trim().is_empty();
            let col = &mut cols[c];
            match col {
                Builder::Pending(k) if empty => *k += 1,
                Builder::Pending(k) => {
                    *col = if let Some(x) = parse_number(&cell) {
                        let mut v = vec![f64::NAN; *k];
                        v.push(if x.is_finite() { x } else { f64::NAN });
                        Builder::Numeric(v)
                    } else {
                        let mut v = vec![String::new(); *k];
                        v.push(cell);
                        Builder::Text(v)
                    };
                }
                Builder::Numeric(v) if empty => v.push(f64::NAN),
                Builder::Numeric(v) => match parse_number(&cell) {
                    Some(x) => v.push(if x.is_finite() { x } else { f64::NAN }),
                    None => {
                        return Err(err(
                            line,
                            format!("column `{}`: `{cell}` is not a number", names[c]),
                        ));
                    }
                },
                Builder::Text(v) => v.push(cell),
            }
        }
        rows += 1;
        Ok(())
    })?;
    let Some(names) = names else {
        return Err(err(1, "empty file: expected a header line".into()));
    };
    let file = path.file_name().map_or_else(
        || path.display().to_string(),
        |f| f.to_string_lossy().into_owned(),
    );
    let mut out_names = Vec::with_capacity(names.len());
    let mut columns = Vec::with_capacity(names.len());
    for (b, name) in cols.into_iter().zip(names) {
        match b {
            Builder::Pending(k) => columns.push(Column::Numeric(vec![f64::NAN; k])),
            Builder::Numeric(v) => columns.push(Column::Numeric(v)),
            Builder::Text(v) => {
                if let Some(parts) = split_states(&v) {
                    // One column per goal: `automata` = "0-2" gives `automata[0]`, `automata[1]`.
                    for (g, p) in parts.into_iter().enumerate() {
                        out_names.push(format!("{name}[{g}]"));
                        columns.push(Column::Numeric(p));
                    }
                    continue;
                }
                notes.push(format!(
                    "{file}: column `{name}` is not numeric and is not plotted"
                ));
                columns.push(Column::Text(v));
            }
        }
        out_names.push(name);
    }
    let names = out_names;
    Ok(Table {
        names,
        columns,
        rows,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> Result<Table, ReportError> {
        parse(s, Path::new("m.csv"))
    }

    #[test]
    fn reads_numbers_booleans_and_missing_cells() {
        let t = p("episode,return,success,loss\r\n1,-3.5,false,\n2,4,true,0.25\n").unwrap();
        assert_eq!(t.rows, 2);
        assert_eq!(t.numeric("episode").unwrap(), &[1.0, 2.0]);
        assert_eq!(t.numeric("success").unwrap(), &[0.0, 1.0]);
        let loss = t.numeric("loss").unwrap();
        assert!(loss[0].is_nan() && loss[1] == 0.25);
    }

    #[test]
    fn text_columns_are_kept_but_noted() {
        let t = p("episode,state\n1,\"q0, start\"\n2,\"say \"\"hi\"\"\"\n").unwrap();
        assert_eq!(
            t.columns[1],
            Column::Text(vec!["q0, start".into(), "say \"hi\"".into()])
        );
        assert_eq!(t.notes.len(), 1);
    }

    #[test]
    fn bad_number_names_line_and_column() {
        let e = p("episode,return\n1,2\n2,abc\n").unwrap_err().to_string();
        assert_eq!(e, "m.csv:3: column `return`: `abc` is not a number");
    }

    #[test]
    fn ragged_row_is_an_error_but_a_cut_last_line_is_dropped() {
        let e = p("a,b\n1,2\n3\n4,5\n").unwrap_err().to_string();
        assert_eq!(e, "m.csv:3: 1 fields, but the header has 2");
        let t = p("a,b\n1,2\n3").unwrap();
        assert_eq!(t.rows, 1);
        assert_eq!(t.notes.len(), 1);
    }

    #[test]
    fn dash_joined_states_become_one_column_per_goal() {
        let t = p("episode,automata\n1,\n2,0-2\n3,1-3\n").unwrap();
        assert_eq!(t.names, ["episode", "automata[0]", "automata[1]"]);
        let a0 = t.numeric("automata[0]").unwrap();
        assert!(a0[0].is_nan() && a0[1..] == [0.0, 1.0]);
        assert_eq!(t.numeric("automata[1]").unwrap()[1..], [2.0, 3.0]);
        // Mixed part counts or other text stay text.
        let t = p("a\n1-2\n1-2-3\n").unwrap();
        assert!(matches!(t.columns[0], Column::Text(_)));
    }

    #[test]
    fn header_problems() {
        assert!(p("").unwrap_err().to_string().contains("empty file"));
        assert!(
            p("a,a\n")
                .unwrap_err()
                .to_string()
                .contains("duplicate column `a`")
        );
        assert!(
            p("a,\"x\n")
                .unwrap_err()
                .to_string()
                .contains("unterminated")
        );
    }
}
