//! Recording CSV (DESIGN.md §5): header `time,r,u,y` (s, m, V, m); `r` optional in open-loop data;
//! extra columns kept (as text) and otherwise ignored. Bad input is an error naming file, line, column.

use std::path::Path;

/// Relative tolerance on the sample period: a step differing from the median by more is irregular.
pub const SAMPLING_TOLERANCE: f64 = 0.05;
/// Fewest samples a recording may have to be useful for identification or diagnosis.
pub const MIN_SAMPLES: usize = 50;
mod status;

pub use status::{STATUS_COLUMN, STATUS_OK};

#[derive(Clone, Debug)]
pub struct Recording {
    pub time: Vec<f64>,
    pub r: Option<Vec<f64>>,
    pub u: Vec<f64>,
    pub y: Vec<f64>,
    /// Extra columns (name, values as text), written back unchanged.
    pub extra: Vec<(String, Vec<String>)>,
    /// The text line of each sample (for errors found after parsing); k + 2 when not read from text.
    lines: Vec<usize>,
}

/// Equal samples and columns; where they were read from does not count.
impl PartialEq for Recording {
    fn eq(&self, other: &Self) -> bool {
        (&self.time, &self.r, &self.u, &self.y, &self.extra)
            == (&other.time, &other.r, &other.u, &other.y, &other.extra)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("{file}: {msg}")]
    File { file: String, msg: String },
    #[error("{file}, line {line}: {msg}")]
    Line { file: String, line: usize, msg: String },
    #[error("{file}, line {line}, column `{column}`: {msg}")]
    Cell { file: String, line: usize, column: String, msg: String },
}

/// Line numbers from byte offsets into the text. The CSV reader's own line count is off after a
/// blank line and, for `\r\n` files, by one on every row (it takes a record's position before
/// it consumes the `\n` that ended the one before), so a record's line is counted here: from its
/// byte offset, past any line breaks there, to its first character. Offsets come in increasing
/// order, so the count runs once over the text.
struct LineCounter<'t> {
    text: &'t [u8],
    at: usize,
    line: usize,
}

impl<'t> LineCounter<'t> {
    fn new(text: &'t str) -> Self {
        LineCounter { text: text.as_bytes(), at: 0, line: 1 }
    }

    fn line_at(&mut self, byte: u64) -> usize {
        let mut b = (byte as usize).min(self.text.len());
        while b < self.text.len() && matches!(self.text[b], b'\r' | b'\n') {
            b += 1;
        }
        if b >= self.at {
            self.line += self.text[self.at..b].iter().filter(|&&c| c == b'\n').count();
            self.at = b;
        }
        self.line
    }
}

/// A row the CSV reader refused: a row with fewer or more fields than the header names the column
/// it lacks or the count it has; anything else keeps the reader's own words.
fn row_error(file: &str, names: &[String], line: usize, e: csv::Error) -> RecordingError {
    match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } if (*len as usize) < names.len() => {
            RecordingError::Cell {
                file: file.into(),
                line,
                column: names[*len as usize].clone(),
                msg: format!("missing: the row has {len} of the header's {expected_len} fields"),
            }
        }
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => RecordingError::Line {
            file: file.into(),
            line,
            msg: format!("the row has {len} fields where the header `{}` names {expected_len}", names.join(",")),
        },
        _ => RecordingError::Line { file: file.into(), line, msg: e.to_string() },
    }
}

impl Recording {
    /// A recording from sampled signals (time = k·ts).
    pub fn from_samples(ts: f64, r: Option<Vec<f64>>, u: Vec<f64>, y: Vec<f64>) -> Self {
        let time = (0..u.len()).map(|k| k as f64 * ts).collect();
        let lines = (0..u.len()).map(|k| k + 2).collect();
        Recording { time, r, u, y, extra: Vec::new(), lines }
    }

    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Drop the first `n` samples of every column (a warm-up that is not part of the record); the
    /// times of the rest are kept, so events timed from the start keep their times.
    pub fn drop_first(&mut self, n: usize) {
        self.keep_rows(n.min(self.len())..self.len());
    }

    /// Keep only the samples in `rows` (times unchanged, as with [`drop_first`](Self::drop_first)).
    pub(crate) fn keep_rows(&mut self, rows: std::ops::Range<usize>) {
        fn keep<T>(v: &mut Vec<T>, rows: &std::ops::Range<usize>) {
            let end = rows.end.min(v.len());
            v.truncate(end);
            v.drain(..rows.start.min(end));
        }
        keep(&mut self.time, &rows);
        keep(&mut self.u, &rows);
        keep(&mut self.y, &rows);
        keep(&mut self.lines, &rows);
        if let Some(r) = self.r.as_mut() {
            keep(r, &rows);
        }
        for (_, col) in self.extra.iter_mut() {
            keep(col, &rows);
        }
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Sample period: the median time step, rounded to the nanosecond (time columns written as
    /// `k·Ts` carry rounding noise that should not end up in model files).
    pub fn ts(&self) -> f64 {
        let mut d: Vec<f64> = self.time.windows(2).map(|w| w[1] - w[0]).collect();
        if d.is_empty() {
            return f64::NAN;
        }
        d.sort_by(|a, b| a.total_cmp(b));
        (d[d.len() / 2] * 1e9).round() / 1e9
    }

    /// Read and validate a recording file. `name` in errors is the path as given.
    pub fn read_csv(path: &Path) -> Result<Self, RecordingError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| RecordingError::File { file: file.clone(), msg: format!("cannot read: {e}") })?;
        Self::parse_csv(&text, &file)
    }

    /// Parse and validate CSV text; `file` names the source in errors.
    pub fn parse_csv(text: &str, file: &str) -> Result<Self, RecordingError> {
        let ferr = |msg: String| RecordingError::File { file: file.into(), msg };
        let mut rdr = csv::ReaderBuilder::new().trim(csv::Trim::All).flexible(false).from_reader(text.as_bytes());
        let headers = rdr.headers().map_err(|e| ferr(format!("cannot read the header: {e}")))?.clone();
        let names: Vec<String> = headers.iter().map(str::to_string).collect();
        let find = |n: &str| names.iter().position(|h| h == n);
        let (it, iu, iy) = match (find("time"), find("u"), find("y")) {
            (Some(a), Some(b), Some(c)) => (a, b, c),
            _ => {
                let missing: Vec<&str> = ["time", "u", "y"].into_iter().filter(|n| find(n).is_none()).collect();
                return Err(ferr(format!(
                    "missing column(s) {} (header is `{}`; expected time,r,u,y)",
                    missing.join(", "),
                    names.join(",")
                )));
            }
        };
        let ir = find("r");
        let extra_idx: Vec<usize> =
            (0..names.len()).filter(|&i| ![Some(it), Some(iu), Some(iy), ir].contains(&Some(i))).collect();
        let mut rec = Recording {
            time: Vec::new(),
            r: ir.map(|_| Vec::new()),
            u: Vec::new(),
            y: Vec::new(),
            extra: extra_idx.iter().map(|&i| (names[i].clone(), Vec::new())).collect(),
            lines: Vec::new(),
        };
        let mut lines = LineCounter::new(text);

        for (row, result) in rdr.records().enumerate() {
            let fallback = row + 2; // header is line 1 (the reader skips blank lines)
            let mut line_of = |p: Option<&csv::Position>| p.map_or(fallback, |p| lines.line_at(p.byte()));
            let record = match result {
                Ok(r) => r,
                Err(e) => return Err(row_error(file, &names, line_of(e.position()), e)),
            };
            let line = line_of(record.position());
            rec.lines.push(line);
            let cell = |i: usize| -> Result<f64, RecordingError> {
                let s = record.get(i).unwrap_or("");
                let v: f64 = s.parse().map_err(|_| RecordingError::Cell {
                    file: file.into(),
                    line,
                    column: names[i].clone(),
                    msg: format!("`{s}` is not a number"),
                })?;
                if !v.is_finite() {
                    return Err(RecordingError::Cell {
                        file: file.into(),
                        line,
                        column: names[i].clone(),
                        msg: format!("value `{s}` is not finite"),
                    });
                }
                Ok(v)
            };
            rec.time.push(cell(it)?);
            rec.u.push(cell(iu)?);
            rec.y.push(cell(iy)?);
            if let (Some(i), Some(r)) = (ir, rec.r.as_mut()) {
                r.push(cell(i)?);
            }
            for (slot, &i) in rec.extra.iter_mut().zip(&extra_idx) {
                slot.1.push(record.get(i).unwrap_or("").to_string());
            }
            let n = rec.time.len();
            if n >= 2 && rec.time[n - 1] <= rec.time[n - 2] {
                return Err(RecordingError::Cell {
                    file: file.into(),
                    line,
                    column: "time".into(),
                    msg: format!("time is not increasing ({} after {})", rec.time[n - 1], rec.time[n - 2]),
                });
            }
        }
        rec.check_sampling(file, &rec.lines)?;
        Ok(rec)
    }

    /// `lines[k]`: the text line of sample k, for the error.
    fn check_sampling(&self, file: &str, lines: &[usize]) -> Result<(), RecordingError> {
        if self.len() < MIN_SAMPLES {
            return Err(RecordingError::File {
                file: file.into(),
                msg: format!("too short: {} samples, at least {MIN_SAMPLES} needed", self.len()),
            });
        }
        let ts = self.ts();
        for (k, w) in self.time.windows(2).enumerate() {
            let d = w[1] - w[0];
            if (d - ts).abs() > SAMPLING_TOLERANCE * ts {
                return Err(RecordingError::Cell {
                    file: file.into(),
                    line: lines.get(k + 1).copied().unwrap_or(k + 3),
                    column: "time".into(),
                    msg: format!("irregular sampling: step {d:.6} s where the recording's period is {ts:.6} s"),
                });
            }
        }
        Ok(())
    }

    /// Write as CSV: `time,[r,]u,y` then the extra columns. Full precision (round-trips exactly).
    /// Whole or not at all ([`crate::fsio`]); an error names the file.
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        let mut file = crate::fsio::AtomicFile::create(path)?;
        self.write_csv_to(&mut file)?;
        file.commit()
    }

    fn write_csv_to(&self, out: &mut impl std::io::Write) -> std::io::Result<()> {
        let mut w = csv::Writer::from_writer(out);
        let mut header = vec!["time".to_string()];
        if self.r.is_some() {
            header.push("r".into());
        }
        header.extend(["u".to_string(), "y".to_string()]);
        header.extend(self.extra.iter().map(|(n, _)| n.clone()));
        w.write_record(&header)?;
        for k in 0..self.len() {
            let mut row = vec![self.time[k].to_string()];
            if let Some(r) = &self.r {
                row.push(r[k].to_string());
            }
            row.push(self.u[k].to_string());
            row.push(self.y[k].to_string());
            row.extend(self.extra.iter().map(|(_, v)| v[k].clone()));
            w.write_record(&row)?;
        }
        w.flush()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(super) fn csv_text(n: usize) -> String {
        let mut s = String::from("time,r,u,y,status\n");
        for k in 0..n {
            s += &format!("{},{},{},{},ok\n", k as f64 * 0.01, 0.1, (k as f64 * 0.1).sin(), 0.001 * k as f64);
        }
        s
    }

    #[test]
    fn parses_and_round_trips() {
        let rec = Recording::parse_csv(&csv_text(100), "a.csv").unwrap();
        assert_eq!(rec.len(), 100);
        assert!((rec.ts() - 0.01).abs() < 1e-12);
        assert_eq!(rec.extra[0].0, "status");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("b.csv");
        rec.write_csv(&p).unwrap();
        assert_eq!(Recording::read_csv(&p).unwrap(), rec);
    }

    #[test]
    fn missing_column_named() {
        let e = Recording::parse_csv("time,r,y\n0,0,0\n", "x.csv").unwrap_err().to_string();
        assert!(e.contains("x.csv") && e.contains("missing column(s) u"), "{e}");
    }

    #[test]
    fn nan_names_line_and_column() {
        let t = csv_text(100).replacen("0.1,0.09983341664682815", "0.1,NaN", 1);
        let e = Recording::parse_csv(&t, "x.csv").unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("`u`"), "{e}");
    }

    #[test]
    fn short_and_long_rows_name_what_is_wrong() {
        let mut lines: Vec<String> = csv_text(100).lines().map(str::to_string).collect();
        let header = lines[0].clone();
        let cut = lines[5].rsplit_once(',').unwrap().0.to_string();
        lines[5] = cut;
        let e = Recording::parse_csv(&lines.join("\n"), "x.csv").unwrap_err().to_string();
        let last = header.rsplit(',').next().unwrap();
        assert!(e.starts_with(&format!("x.csv, line 6, column `{last}`: missing")), "{e}");
        let mut lines: Vec<String> = csv_text(100).lines().map(str::to_string).collect();
        lines[7].push_str(",1");
        let e = Recording::parse_csv(&lines.join("\n"), "x.csv").unwrap_err().to_string();
        assert!(e.starts_with("x.csv, line 8: the row has 6 fields where the header"), "{e}");
    }

    /// The line of `needle` in `text`, counted by hand (1-based; `str::lines` takes `\r\n` too).
    fn line_of(text: &str, needle: &str) -> usize {
        1 + text.lines().position(|l| l.contains(needle)).unwrap()
    }

    #[test]
    fn line_numbers_hold_after_blank_lines_and_with_crlf() {
        // Row k = 20 is `0.2,…`; the bad value goes on the row right after a blank line, then on
        // a later one, then as an irregular time step after the blank.
        let blank = csv_text(100).replacen("\n0.2,", "\n\n0.2,", 1);
        for (what, t) in [
            ("right after the blank", blank.replacen("\n0.2,0.1,", "\n0.2,NaN,", 1)),
            ("after the blank", blank.replacen("\n0.3,0.1,", "\n0.3,NaN,", 1)),
            ("CRLF", csv_text(100).replace('\n', "\r\n").replacen("\n0.3,0.1,", "\n0.3,NaN,", 1)),
            ("CRLF after a blank", blank.replace('\n', "\r\n").replacen("\n0.2,0.1,", "\n0.2,NaN,", 1)),
        ] {
            let e = Recording::parse_csv(&t, "x.csv").unwrap_err().to_string();
            let want = line_of(&t, "NaN");
            assert!(e.starts_with(&format!("x.csv, line {want}, column `r`:")), "{what}: want line {want}: {e}");
        }
        let t = blank.replacen("\n0.3,", "\n0.303,", 1);
        let e = Recording::parse_csv(&t, "x.csv").unwrap_err().to_string();
        let want = line_of(&t, "0.303,");
        assert!(e.starts_with(&format!("x.csv, line {want}, column `time`: irregular")), "{e}");
        let mut short: Vec<&str> = blank.split('\n').collect();
        let k = short.iter().position(|l| l.starts_with("0.2,")).unwrap();
        short[k] = "0.2,0.1";
        let t = short.join("\r\n");
        let e = Recording::parse_csv(&t, "x.csv").unwrap_err().to_string();
        assert!(e.starts_with(&format!("x.csv, line {}, column `u`: missing", k + 1)), "{e}");
    }

    #[test]
    fn time_not_increasing_named() {
        let t = csv_text(100).replacen("\n0.02,", "\n0.005,", 1);
        let e = Recording::parse_csv(&t, "x.csv").unwrap_err().to_string();
        assert!(e.contains("line 4") && e.contains("not increasing"), "{e}");
    }

    #[test]
    fn too_short_and_irregular() {
        assert!(Recording::parse_csv(&csv_text(10), "x.csv").unwrap_err().to_string().contains("too short"));
        let t = csv_text(100).replacen("\n0.5,", "\n0.503,", 1);
        assert!(Recording::parse_csv(&t, "x.csv").unwrap_err().to_string().contains("irregular"));
    }
}
