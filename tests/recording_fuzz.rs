//! Seeded random damage to a good recording CSV (cells replaced by junk, bytes deleted or
//! inserted, lines duplicated, swapped, blanked or cut, CRLF endings, the header lost): the
//! reader never panics, and what it says holds up against the text itself, read here with
//! nothing but `split`:
//! - an error names the file, and a line that exists;
//! - in files without quotes (where a record is a line), the line an error names is the line at
//!   fault: the bad cell is in the named column there, a row of the wrong width has that width,
//!   a time that does not increase is not above the line before;
//! - a recording it accepts is finite and strictly increasing in time, and (without quotes) has
//!   every data line's values in order, as `split` and `parse` read them.

use epa::recording::{Recording, RecordingError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const FILE: &str = "damaged.csv";
const CASES: usize = 4000;

fn good_csv() -> String {
    let mut s = String::from("time,r,u,y,status\n");
    for k in 0..60 {
        let t = k as f64 * 0.01;
        s.push_str(&format!("{t},{},{},{},ok\n", 0.1, (k as f64 * 0.3).sin(), 0.001 * k as f64));
    }
    s
}

const JUNK: [&str; 12] = ["", "nan", "inf", "-inf", "1e999", "abc", "0x10", "1,2", "-", "1e-400", " 7 ", "NaN"];
const BYTES: [char; 14] = [',', '\n', '\r', '"', ' ', 'e', '-', '.', '0', '9', '\t', 'x', 'é', ';'];

fn damage(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        return text.to_string() + "time,u,y\n";
    }
    match rng.gen_range(0..9) {
        0 | 1 => {
            // a cell replaced by junk
            let i = rng.gen_range(0..lines.len());
            let mut cells: Vec<String> = lines[i].split(',').map(str::to_string).collect();
            let j = rng.gen_range(0..cells.len());
            cells[j] = JUNK[rng.gen_range(0..JUNK.len())].to_string();
            lines[i] = cells.join(",");
        }
        2 => {
            let i = rng.gen_range(0..lines.len());
            let l = lines[i].clone();
            lines.insert(i, l);
        }
        3 => {
            let (i, j) = (rng.gen_range(0..lines.len()), rng.gen_range(0..lines.len()));
            lines.swap(i, j);
        }
        4 => {
            let i = rng.gen_range(0..=lines.len());
            lines.insert(i, String::new());
        }
        5 => {
            let n = rng.gen_range(0..lines.len());
            lines.truncate(n);
        }
        6 => {
            lines.remove(0);
        }
        _ => {
            // a byte deleted or inserted anywhere (on char boundaries: the text stays UTF-8)
            let mut chars: Vec<char> = lines.join("\n").chars().collect();
            let i = rng.gen_range(0..=chars.len()).min(chars.len().saturating_sub(1));
            if rng.gen_bool(0.5) && !chars.is_empty() {
                chars.remove(i);
            } else {
                chars.insert(i, BYTES[rng.gen_range(0..BYTES.len())]);
            }
            return chars.into_iter().collect::<String>() + "\n";
        }
    }
    let eol = if rng.gen_bool(0.2) { "\r\n" } else { "\n" };
    lines.join(eol) + eol
}

/// The records of a text without quotes or lone `\r` (where a record is a line), read with
/// nothing but `split`: (line number, trimmed fields), blank lines left out.
fn records(text: &str) -> Option<Vec<(usize, Vec<&str>)>> {
    let lone_cr = text.match_indices('\r').any(|(i, _)| !text[i + 1..].starts_with('\n'));
    if text.contains('"') || lone_cr {
        return None;
    }
    let lines = text.split('\n').map(|l| l.strip_suffix('\r').unwrap_or(l));
    Some(
        lines
            .enumerate()
            .filter(|(_, l)| !l.is_empty())
            .map(|(i, l)| (i + 1, l.split(',').map(str::trim).collect()))
            .collect(),
    )
}

/// The text between the first pair of backticks: the bad cell as the message quotes it.
fn quoted(msg: &str) -> Option<&str> {
    let a = msg.find('`')?;
    let b = msg[a + 1..].find('`')?;
    Some(&msg[a + 1..a + 1 + b])
}

/// What an error says about a line, checked against that line of the text.
fn check_error_line(records: &[(usize, Vec<&str>)], e: &RecordingError) -> Result<(), String> {
    let (line, msg, column) = match e {
        RecordingError::File { .. } => return Ok(()),
        RecordingError::Line { line, msg, .. } => (*line, msg, None),
        RecordingError::Cell { line, msg, column, .. } => (*line, msg, Some(column.as_str())),
    };
    let header = &records.first().ok_or("an error on a line of an empty text")?.1;
    let at = records.iter().position(|(n, _)| *n == line).ok_or(format!("line {line} is blank or absent"))?;
    let fields = &records[at].1;
    let col = |name: &str| header.iter().position(|h| *h == name);
    if msg.contains("is not a number") || msg.contains("is not finite") {
        let token = quoted(msg).ok_or("no quoted cell")?;
        let c = column.and_then(col).ok_or("the column is not in the header")?;
        if fields.get(c) != Some(&token.trim()) {
            return Err(format!("line {line} has {:?} in that column, not `{token}`", fields.get(c)));
        }
    } else if msg.contains("fields") {
        if fields.len() == header.len() {
            return Err(format!("line {line} has the header's {} fields", fields.len()));
        }
    } else if msg.contains("time is not increasing") {
        let c = col("time").ok_or("no time column")?;
        let t = |f: &Vec<&str>| f.get(c).and_then(|x| x.parse::<f64>().ok());
        let (now, before) = (t(fields), at.checked_sub(1).and_then(|p| t(&records[p].1)));
        if !matches!((now, before), (Some(n), Some(b)) if n <= b) {
            return Err(format!("line {line}: time {now:?} after {before:?} does increase"));
        }
    }
    Ok(())
}

/// An accepted recording against the text read with `split`: every data line, every value.
fn check_accepted(records: &[(usize, Vec<&str>)], rec: &Recording) -> Result<(), String> {
    let header = &records[0].1;
    let col = |name: &str| header.iter().position(|h| *h == name);
    let value = |f: &Vec<&str>, c: usize| f[c].parse::<f64>().map_err(|e| format!("{:?}: {e}", f[c]));
    let data = &records[1..];
    if data.len() != rec.len() {
        return Err(format!("accepted {} samples from {} data lines", rec.len(), data.len()));
    }
    let (ct, cu, cy) = (col("time").ok_or("no time")?, col("u").ok_or("no u")?, col("y").ok_or("no y")?);
    for (k, (line, f)) in data.iter().enumerate() {
        let r_ok = match (col("r"), &rec.r) {
            (Some(c), Some(r)) => value(f, c)? == r[k],
            (None, None) => true,
            _ => false,
        };
        if value(f, ct)? != rec.time[k] || value(f, cu)? != rec.u[k] || value(f, cy)? != rec.y[k] || !r_ok {
            return Err(format!("sample {k} differs from line {line}"));
        }
    }
    Ok(())
}

fn check(text: &str) -> Result<(), String> {
    let parsed =
        std::panic::catch_unwind(|| Recording::parse_csv(text, FILE)).map_err(|_| "parse_csv panicked".to_string())?;
    let n_lines = text.lines().count();
    let records = records(text);
    match parsed {
        Err(e) => {
            let shown = e.to_string();
            if !shown.starts_with(FILE) {
                return Err(format!("error does not name the file: {shown}"));
            }
            if let RecordingError::Line { line, .. } | RecordingError::Cell { line, .. } = &e {
                if *line < 1 || *line > n_lines {
                    return Err(format!("line {line} does not exist ({n_lines} lines): {shown}"));
                }
            }
            match records {
                Some(r) => check_error_line(&r, &e).map_err(|why| format!("{why}: {shown}")),
                None => Ok(()),
            }
        }
        Ok(rec) => {
            let n = rec.len();
            let columns_agree = rec.u.len() == n && rec.y.len() == n && rec.r.as_ref().is_none_or(|r| r.len() == n);
            if !columns_agree {
                return Err("accepted with columns of different lengths".into());
            }
            let finite =
                rec.time.iter().chain(&rec.u).chain(&rec.y).chain(rec.r.iter().flatten()).all(|v| v.is_finite());
            if !finite {
                return Err("accepted a non-finite value".into());
            }
            if rec.time.windows(2).any(|w| w[1] <= w[0]) {
                return Err("accepted a time column that does not increase".into());
            }
            match records {
                Some(r) => check_accepted(&r, &rec),
                None => Ok(()),
            }
        }
    }
}

#[test]
fn damaged_recordings_are_refused_at_the_right_line_or_read_value_for_value() {
    let good = good_csv();
    check(&good).unwrap();
    assert_eq!(Recording::parse_csv(&good, FILE).unwrap().len(), 60);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut refused, mut accepted) = (0, 0);
    for case in 0..CASES {
        let mut text = good.clone();
        for _ in 0..rng.gen_range(1..=3) {
            text = damage(&text, &mut rng);
        }
        if let Err(why) = check(&text) {
            panic!("case {case}: {why}\n--- text ---\n{text}");
        }
        match Recording::parse_csv(&text, FILE) {
            Ok(_) => accepted += 1,
            Err(_) => refused += 1,
        }
    }
    // Both outcomes occur often enough for the checks above to mean something.
    assert!(refused > CASES / 4 && accepted > CASES / 20, "refused {refused}, accepted {accepted}");
}
