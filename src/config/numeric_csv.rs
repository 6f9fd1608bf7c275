//! The one reader of numeric CSV input (`inverse-dynamics`' states, `identify`'s and `replay`'s
//! measured runs): a header that must be exactly the expected columns (a UTF-8 byte-order mark
//! and surrounding spaces allowed), then rows of finite numbers. Blank lines are skipped; every
//! error names the file's own line number (1-based) and the column.

use super::checker::{echo, number_text};

/// A refused CSV file: the file, the line and what is wrong, in one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CsvError {
    #[error("{file}: is not UTF-8 text")]
    NotText { file: String },
    #[error("{file}: line 1: header is '{found}'; must be '{expected}'")]
    Header {
        file: String,
        found: String,
        expected: String,
    },
    #[error("{file}: line {line}: has {found} fields; must have {expected} ({header})")]
    FieldCount {
        file: String,
        line: usize,
        found: usize,
        expected: usize,
        header: String,
    },
    #[error("{file}: line {line}: column {column}: `{value}` is not a finite number")]
    NotANumber {
        file: String,
        line: usize,
        column: String,
        value: String,
    },
    #[error(
        "{file}: line {line}: column {column}: {what} {} is out of range; allowed {allowed}",
        number_text(*value)
    )]
    OutOfRange {
        file: String,
        line: usize,
        column: String,
        what: &'static str,
        value: f64,
        allowed: String,
    },
}

/// One data row: its line in the file and its values, in column order.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub line: usize,
    pub values: Vec<f64>,
}

/// Reads `bytes` (named `file` in errors) whose header must be `columns`, in order.
pub fn read_numeric_csv(bytes: &[u8], file: &str, columns: &[&str]) -> Result<Vec<Row>, CsvError> {
    let text = std::str::from_utf8(bytes).map_err(|_| CsvError::NotText {
        file: file.to_string(),
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate();
    let header = lines.next().map_or("", |(_, l)| l.trim());
    let found: Vec<&str> = header.split(',').map(str::trim).collect();
    let expected = columns.join(",");
    if found != columns {
        return Err(CsvError::Header {
            file: file.to_string(),
            found: echo(header),
            expected,
        });
    }
    let mut rows = Vec::new();
    for (i, line) in lines {
        let n = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != columns.len() {
            return Err(CsvError::FieldCount {
                file: file.to_string(),
                line: n,
                found: fields.len(),
                expected: columns.len(),
                header: expected,
            });
        }
        let values = fields
            .iter()
            .zip(columns)
            .map(|(f, c)| match f.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(CsvError::NotANumber {
                    file: file.to_string(),
                    line: n,
                    column: c.to_string(),
                    value: echo(f),
                }),
            })
            .collect::<Result<Vec<f64>, _>>()?;
        rows.push(Row { line: n, values });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    const COLS: [&str; 3] = ["t", "a", "b"];

    #[test]
    fn rows_keep_their_line_and_errors_name_line_and_column() {
        let rows =
            read_numeric_csv(b"\xef\xbb\xbf t, a ,b\n0,1,2\n\n1,3,4\n", "f.csv", &COLS).unwrap();
        assert_eq!(rows[1].line, 4);
        assert_eq!(rows[1].values, [1.0, 3.0, 4.0]);
        let e = read_numeric_csv(b"t,a,b\n0,1,2\n1,x\x1b[2J,4\n", "f.csv", &COLS)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "f.csv: line 3: column a: `x\\u{1b}[2J` is not a finite number"
        );
        let e = read_numeric_csv(b"t,a,b\n0,1\n", "f.csv", &COLS).unwrap_err();
        assert!(
            matches!(
                e,
                CsvError::FieldCount {
                    line: 2,
                    found: 2,
                    ..
                }
            ),
            "{e}"
        );
        let e = read_numeric_csv(b"t,a,c\n", "f.csv", &COLS).unwrap_err();
        assert!(e.to_string().contains("line 1: header is 't,a,c'"), "{e}");
        let e = read_numeric_csv(b"t,a,b\n0,inf,1\n", "f.csv", &COLS).unwrap_err();
        assert!(e.to_string().contains("column a: `inf`"), "{e}");
    }
}
