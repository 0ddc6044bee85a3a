//! Seeded random damage to a good recording CSV (cells replaced by junk, bytes deleted or
//! inserted, lines duplicated, swapped, blanked or cut, CRLF endings, the header lost): the
//! reader never panics, and what it says holds up against the text itself, read here with
//! nothing but `split`:
//! - an error names the file, and a line that exists;
//! - a bad cell's text is on the line the error names (files without quotes, where a record is
//!   one line);
//! - a recording it accepts is finite, strictly increasing in time, and has one sample per
//!   non-blank data line.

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

/// Line `n` (1-based) of the text, split on `\n` only, as an editor shows it.
fn line(text: &str, n: usize) -> Option<&str> {
    text.split('\n').nth(n.checked_sub(1)?)
}

/// The text between the first pair of backticks: the bad cell as the message quotes it.
fn quoted(msg: &str) -> Option<&str> {
    let a = msg.find('`')?;
    let b = msg[a + 1..].find('`')?;
    Some(&msg[a + 1..a + 1 + b])
}

fn check(text: &str) -> Result<(), String> {
    let parsed =
        std::panic::catch_unwind(|| Recording::parse_csv(text, FILE)).map_err(|_| "parse_csv panicked".to_string())?;
    let n_lines = text.split('\n').count();
    match parsed {
        Err(e) => {
            let shown = e.to_string();
            if !shown.starts_with(FILE) {
                return Err(format!("error does not name the file: {shown}"));
            }
            let (line_no, msg) = match &e {
                RecordingError::File { .. } => return Ok(()),
                RecordingError::Line { line, msg, .. } | RecordingError::Cell { line, msg, .. } => (*line, msg),
            };
            if line_no < 1 || line_no > n_lines {
                return Err(format!("line {line_no} does not exist ({n_lines} lines): {shown}"));
            }
            let bad_cell = msg.contains("is not a number") || msg.contains("is not finite");
            if let (true, false, RecordingError::Cell { .. }) = (bad_cell, text.contains('"'), &e) {
                let token = quoted(msg).ok_or_else(|| format!("no quoted cell in {shown}"))?;
                let on_line =
                    line(text, line_no).is_some_and(|l| l.split([',', '\r']).any(|f| f.trim() == token.trim()));
                if !on_line {
                    return Err(format!("`{token}` is not on line {line_no}: {:?}; {shown}", line(text, line_no)));
                }
            }
            Ok(())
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
            if !text.contains('"') {
                let records = text.split(['\n', '\r']).filter(|l| !l.is_empty()).count() - 1;
                if records != n {
                    return Err(format!("accepted {n} samples from {records} data lines"));
                }
            }
            Ok(())
        }
    }
}

#[test]
fn damaged_recordings_are_refused_with_true_line_numbers_or_read_faithfully() {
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
