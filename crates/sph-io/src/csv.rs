//! Numeric CSV series: a header row of column names, then one row of numbers per record.
//!
//! Lines that begin with `#` are comments (provenance, units) and blank lines are ignored, as in
//! the reference data under `data/reference/`. Fields are separated by commas; surrounding
//! spaces are ignored. Numbers are written with the shortest digits that read back exactly.

use crate::fsutil::read_text;
use crate::vtk::format_f64;
use crate::{IoError, IoResult};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Appends numeric rows to a CSV file, flushing after each row so the file is readable (up to
/// the last complete row) at any time, including after a crash.
#[derive(Debug)]
pub struct CsvWriter {
    path: PathBuf,
    columns: usize,
    rows: usize,
    out: BufWriter<File>,
}

impl CsvWriter {
    /// Create (or truncate) `path` and write the header row.
    ///
    /// Errors if the header is empty or a name is empty or contains a comma, a newline or a
    /// leading `#`.
    pub fn create(path: impl AsRef<Path>, header: &[&str]) -> IoResult<Self> {
        Self::create_with_comments(path, &[], header)
    }

    /// As [`create`](CsvWriter::create), writing first one `# …` line per entry of `comments`
    /// (e.g. units and the scene that produced the data).
    pub fn create_with_comments(
        path: impl AsRef<Path>,
        comments: &[&str],
        header: &[&str],
    ) -> IoResult<Self> {
        let path = path.as_ref().to_path_buf();
        let invalid = |reason: String| IoError::Invalid {
            path: path.clone(),
            what: "CSV header".into(),
            reason,
        };
        if header.is_empty() {
            return Err(invalid("no columns".into()));
        }
        for (k, h) in header.iter().enumerate() {
            if h.trim().is_empty() {
                return Err(invalid(format!("column {} has an empty name", k + 1)));
            }
            if h.contains([',', '\n', '\r']) || h.trim_start().starts_with('#') {
                return Err(invalid(format!(
                    "column name {h:?} contains ',' or a newline or starts with '#'"
                )));
            }
        }
        if let Some(c) = comments.iter().find(|c| c.contains(['\n', '\r'])) {
            return Err(IoError::Invalid {
                path: path.clone(),
                what: "CSV comment".into(),
                reason: format!("{c:?} contains a newline"),
            });
        }
        let file = File::create(&path).map_err(|e| IoError::io(&path, e))?;
        let mut w = Self {
            columns: header.len(),
            rows: 0,
            out: BufWriter::new(file),
            path,
        };
        let mut text = String::new();
        for c in comments {
            text.push_str("# ");
            text.push_str(c);
            text.push('\n');
        }
        text.push_str(
            &header
                .iter()
                .map(|h| h.trim())
                .collect::<Vec<_>>()
                .join(","),
        );
        text.push('\n');
        w.put(&text)?;
        Ok(w)
    }

    /// Reopen the CSV file `path` of an interrupted run to append to it, keeping the comment
    /// lines, the header and the data rows whose first column (the time) is at most `t_keep`,
    /// and dropping the rest: the rows a run wrote after its checkpoint, which the restarted
    /// run writes again. The kept part is rewritten atomically before appending.
    ///
    /// Errors (naming the file) if it cannot be read, does not parse, or its header is not
    /// `header`.
    pub fn resume(path: impl AsRef<Path>, header: &[&str], t_keep: f64) -> IoResult<Self> {
        let path = path.as_ref().to_path_buf();
        let text = read_text(&path)?;
        let table = Table::parse(&text, &path)?;
        if table
            .header
            .iter()
            .map(String::as_str)
            .ne(header.iter().map(|h| h.trim()))
        {
            return Err(IoError::Invalid {
                path,
                what: "CSV header".into(),
                reason: format!(
                    "is `{}`, the run writes `{}`",
                    table.header.join(","),
                    header.join(",")
                ),
            });
        }
        // keep the text up to the first data row after t_keep (comments and the header come
        // first; rows are in time order)
        let (mut kept, mut rows, mut seen_header) = (String::new(), 0usize, false);
        for raw in text.lines() {
            let line = raw.trim();
            if !line.is_empty() && !line.starts_with('#') {
                if seen_header {
                    let t = table.rows[rows][0];
                    if !(t <= t_keep) {
                        break;
                    }
                    rows += 1;
                } else {
                    seen_header = true;
                }
            }
            kept.push_str(raw);
            kept.push('\n');
        }
        crate::fsutil::write_atomic(&path, kept.as_bytes())?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(|e| IoError::io(&path, e))?;
        Ok(Self {
            columns: header.len(),
            rows,
            out: BufWriter::new(file),
            path,
        })
    }

    fn put(&mut self, text: &str) -> IoResult<()> {
        self.out
            .write_all(text.as_bytes())
            .and_then(|_| self.out.flush())
            .map_err(|e| IoError::io(&self.path, e))
    }

    /// Append one row and flush it. Errors (nothing written) unless `row` has one value per
    /// header column.
    pub fn write_row(&mut self, row: &[f64]) -> IoResult<()> {
        if row.len() != self.columns {
            return Err(IoError::RowLength {
                path: self.path.clone(),
                row: self.rows + 1,
                expected: self.columns,
                found: row.len(),
            });
        }
        let text = row
            .iter()
            .map(|v| format_f64(*v))
            .collect::<Vec<_>>()
            .join(",")
            + "\n";
        self.put(&text)?;
        self.rows += 1;
        Ok(())
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Number of data rows written so far.
    pub fn rows(&self) -> usize {
        self.rows
    }
}

/// A numeric table read from CSV.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// Column names, in file order.
    pub header: Vec<String>,
    /// Data rows; each has one value per column.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// Parse CSV text; `source` names it in errors (a path, or e.g. `<string>`).
    pub fn parse(text: &str, source: impl AsRef<Path>) -> IoResult<Self> {
        let path = source.as_ref();
        let mut header: Option<Vec<String>> = None;
        let mut rows = Vec::new();
        for (k, raw) in text.lines().enumerate() {
            let line_no = k + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            match &header {
                None => {
                    if let Some(pos) = cells.iter().position(|c| c.is_empty()) {
                        return Err(IoError::parse(
                            path,
                            line_no,
                            format!("header column {} has an empty name", pos + 1),
                        ));
                    }
                    header = Some(cells.iter().map(|c| c.to_string()).collect());
                }
                Some(h) => {
                    if cells.len() != h.len() {
                        return Err(IoError::parse(
                            path,
                            line_no,
                            format!("{} values, the header has {} columns", cells.len(), h.len()),
                        ));
                    }
                    let row = cells
                        .iter()
                        .zip(h)
                        .map(|(c, name)| {
                            c.parse::<f64>().map_err(|_| {
                                IoError::parse(
                                    path,
                                    line_no,
                                    format!("column `{name}`: {c:?} is not a number"),
                                )
                            })
                        })
                        .collect::<IoResult<Vec<f64>>>()?;
                    rows.push(row);
                }
            }
        }
        let header = header.ok_or_else(|| IoError::format(path, "no header row"))?;
        Ok(Self { header, rows })
    }

    /// Index of a column by name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The values of a column by name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.index(name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// The values of a column by index.
    pub fn column_at(&self, k: usize) -> Option<Vec<f64>> {
        (k < self.header.len()).then(|| self.rows.iter().map(|r| r[k]).collect())
    }
}

/// Read a CSV file (`#` comment lines, one header row, numeric rows); errors name the file and
/// the line.
pub fn read_csv(path: impl AsRef<Path>) -> IoResult<Table> {
    let path = path.as_ref();
    Table::parse(&read_text(path)?, path)
}

/// Parse CSV text, e.g. data embedded with `include_str!`; errors name `<string>` and the line.
pub fn read_csv_str(text: &str) -> IoResult<Table> {
    Table::parse(text, "<string>")
}
