//! The `status` column `epa daq` writes (`ok`, `stale`, `fault:<name>`): which samples were
//! measured. A model fitted through a held position or a valve at null would fit the host's stand-in
//! values, so identification, prediction and diagnosis take only measured samples.

use super::{Recording, RecordingError, MIN_SAMPLES};

/// The column in which `epa daq` marks each tick.
pub const STATUS_COLUMN: &str = "status";
/// A tick whose position was measured and whose command came from the controller.
pub const STATUS_OK: &str = "ok";
const STALE: &str = "stale";
const FAULT: &str = "fault:";
/// The DAQ watchdog's stuck-sensor fault, and how close two readings are to count as one there.
const STUCK: &str = "fault:stuck_sensor";
const STUCK_TOL: f64 = 1e-9;

fn is_ok(s: &str) -> bool {
    s == STATUS_OK
}

fn is_ours(s: &str) -> bool {
    is_ok(s) || s == STALE || s.starts_with(FAULT)
}

/// What a row with status `s` (not `ok`) is, in words.
fn what(s: &str) -> &'static str {
    if s == STALE {
        "no fresh sample came, the host held the last position"
    } else if s.starts_with(FAULT) {
        "after a fault the valve was at null, not under the controller"
    } else {
        "not a status epa daq writes (ok, stale, fault:…)"
    }
}

impl Recording {
    /// The `status` column of an `epa daq` recording: present, one value per sample, and at least
    /// one of them `ok`, `stale` or `fault:…` (then any other value, a torn row say, counts as not
    /// `ok`). A `status` column with none of those is someone else's and stays ignored (§5).
    fn daq_status(&self) -> Option<&[String]> {
        let (_, col) = self.extra.iter().find(|(name, _)| name == STATUS_COLUMN)?;
        (col.len() == self.len() && col.iter().any(|s| is_ours(s))).then_some(col.as_slice())
    }

    /// The text lines of the first and the last sample.
    pub fn line_range(&self) -> Option<(usize, usize)> {
        Some((*self.lines.first()?, *self.lines.last()?))
    }

    /// Keeps only the samples `epa daq` measured (times unchanged), or refuses the recording.
    ///
    /// Rows that end the recording after the last `ok` one and hold a fault are how the run ended
    /// (the host stops, or waits with the valve at null, after a fault; Ctrl-C is one): they are
    /// left out, and the returned note says so. Any other row that is not `ok` is refused, naming
    /// the first; with `longest_ok_stretch` the longest run of `ok` rows (the first of equally long
    /// ones) is kept instead, and the note says which lines. Without the DAQ host's `status` column
    /// the recording is taken as measured throughout (`None`).
    pub fn measured_only(&mut self, file: &str, longest_ok_stretch: bool) -> Result<Option<String>, RecordingError> {
        let Some(status) = self.daq_status() else { return Ok(None) };
        let n = status.len();
        let line = |k: usize| self.lines.get(k).copied().unwrap_or(k + 2);
        let ferr = |msg: String| RecordingError::File { file: file.into(), msg };
        let counted = |rows: &[String]| {
            let mut counts: Vec<(&str, usize)> = Vec::new();
            for s in rows.iter().filter(|s| !is_ok(s)) {
                match counts.iter_mut().find(|(name, _)| *name == s.as_str()) {
                    Some(c) => c.1 += 1,
                    None => counts.push((s.as_str(), 1)),
                }
            }
            let total: usize = counts.iter().map(|c| c.1).sum();
            let list = counts.iter().map(|(name, c)| format!("{c} {name}")).collect::<Vec<_>>().join(", ");
            format!("{total} of {n} rows are not `ok`: {list}")
        };
        let Some(last_ok) = status.iter().rposition(|s| is_ok(s)) else {
            return Err(ferr(format!(
                "no row has status `ok`, nothing was measured under the controller ({})",
                counted(status)
            )));
        };
        let tail = &status[last_ok + 1..];
        let fault = tail.iter().find(|s| s.starts_with(FAULT)).cloned();
        let mut end = if fault.is_some() { last_ok + 1 } else { n };
        // A stuck sensor is found only after it has read one position for a while, and those rows
        // were `ok` when written: the frozen ones are left out too (the first is the last reading).
        if fault.as_deref() == Some(STUCK) {
            let frozen = |k: usize| (self.y[k] - self.y[last_ok]).abs() <= STUCK_TOL;
            while end > 1 && is_ok(&status[end - 2]) && frozen(end - 2) {
                end -= 1;
            }
        }
        let ending = fault.map(|f| (f, line(end), n - end));

        let mut notes = Vec::new();
        let keep = match status[..end].iter().position(|s| !is_ok(s)) {
            None => 0..end,
            Some(first) => {
                let best = longest_run(&status[..end]);
                let span = |r: &std::ops::Range<usize>| {
                    if r.is_empty() {
                        return "none".to_string();
                    }
                    format!(
                        "lines {}–{} ({} samples, {:.2} s)",
                        line(r.start),
                        line(r.end - 1),
                        r.len(),
                        r.len() as f64 * self.ts()
                    )
                };
                let usable = best.len() >= MIN_SAMPLES;
                if !longest_ok_stretch || !usable {
                    let advice = if usable {
                        format!("the longest stretch of `ok` rows is {}: give --only-ok to use it", span(&best))
                    } else {
                        format!(
                            "no stretch of `ok` rows is long enough to use (the longest is {}; at least {MIN_SAMPLES} \
                             samples are needed)",
                            span(&best)
                        )
                    };
                    return Err(RecordingError::Cell {
                        file: file.into(),
                        line: line(first),
                        column: STATUS_COLUMN.into(),
                        msg: format!("`{}`: {} ({}); {advice}", status[first], what(&status[first]), counted(status)),
                    });
                }
                notes.push(format!("using {}, the longest stretch of `ok` rows ({})", span(&best), counted(status)));
                best
            }
        };
        if let Some((fault, at, rows)) = &ending {
            if notes.is_empty() {
                let frozen = if fault == STUCK { ", where the sensor's reading froze" } else { "" };
                notes.push(format!(
                    "left out the run's end: {rows} row{} from line {at} on{frozen} (it ended on `{fault}`)",
                    if *rows == 1 { "" } else { "s" }
                ));
            }
        }
        if keep.len() < MIN_SAMPLES {
            return Err(ferr(format!(
                "too short: {} measured samples before the run ended on `{}`, at least {MIN_SAMPLES} needed",
                keep.len(),
                ending.map_or_else(String::new, |e| e.0)
            )));
        }
        if keep == (0..n) {
            return Ok(None);
        }
        self.keep_rows(keep);
        Ok(Some(format!("{file}: {}", notes.join("; "))))
    }
}

/// The longest run of `ok` values (the first of equally long ones).
fn longest_run(status: &[String]) -> std::ops::Range<usize> {
    let (mut best, mut start) = (0..0, None);
    for k in 0..=status.len() {
        match (status.get(k).is_some_and(|s| is_ok(s)), start) {
            (true, None) => start = Some(k),
            (false, Some(a)) => {
                if k - a > best.len() {
                    best = a..k;
                }
                start = None;
            }
            _ => {}
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::tests::csv_text;

    /// `csv_text(n)` with `status` set on samples `rows` (0-based; line = sample + 2).
    fn with_status(text: &str, rows: std::ops::Range<usize>, status: &str) -> String {
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        for k in rows {
            let (row, _) = lines[k + 1].rsplit_once(',').unwrap();
            lines[k + 1] = format!("{row},{status}");
        }
        lines.join("\n") + "\n"
    }

    /// Sets `y` to `y` on the text lines from index `from` on (a sensor whose reading froze).
    fn freeze_y(lines: &mut [String], from: usize, y: f64) {
        for line in lines.iter_mut().skip(from) {
            let f: Vec<&str> = line.split(',').collect();
            *line = format!("{},{},{},{y},{}", f[0], f[1], f[2], f[4]);
        }
    }

    fn parse(text: &str) -> Recording {
        Recording::parse_csv(text, "rig.csv").unwrap()
    }

    #[test]
    fn a_stale_stretch_is_refused_or_with_only_ok_the_longest_ok_stretch_kept() {
        // 300 samples: stale at 60–62, a fault from 250 on (the run's end).
        let text = with_status(&with_status(&csv_text(300), 60..63, "stale"), 250..300, "fault:stuck_sensor");
        let rec = parse(&text);
        let e = rec.clone().measured_only("rig.csv", false).unwrap_err().to_string();
        for part in [
            "rig.csv, line 62, column `status`: `stale`: no fresh sample came",
            "53 of 300 rows are not `ok`: 3 stale, 50 fault:stuck_sensor",
            "lines 65–251 (187 samples, 1.87 s): give --only-ok",
        ] {
            assert!(e.contains(part), "{part:?} missing from: {e}");
        }
        let mut cut = rec.clone();
        let note = cut.measured_only("rig.csv", true).unwrap().expect("a note");
        assert!(note.starts_with("rig.csv: using lines 65–251 (187 samples"), "{note}");
        assert_eq!(cut.len(), 187);
        assert_eq!((cut.time[0], cut.y[0], cut.time[186]), (rec.time[63], rec.y[63], rec.time[249]));
        assert_eq!(cut.line_range(), Some((65, 251)));
        assert!(cut.extra[0].1.iter().all(|s| s == "ok"));
        assert_eq!(cut.measured_only("rig.csv", false).unwrap(), None, "what is left is measured");
    }

    #[test]
    fn a_run_that_ended_on_a_fault_keeps_what_came_before() {
        // Ctrl-C: one `fault:interrupted` row ends the run.
        let mut rec = parse(&with_status(&csv_text(300), 299..300, "fault:interrupted"));
        let note = rec.measured_only("rig.csv", false).unwrap().expect("a note");
        assert!(
            note.contains("left out the run's end: 1 row from line 301 on (it ended on `fault:interrupted`)"),
            "{note}"
        );
        assert_eq!(rec.len(), 299);
        // A lost sensor: stale ticks, then the fault they raise.
        let text = with_status(&with_status(&csv_text(300), 280..282, "stale"), 282..300, "fault:stale_sample");
        let mut rec = parse(&text);
        rec.measured_only("rig.csv", false).unwrap().expect("a note");
        assert_eq!((rec.len(), rec.line_range()), (280, Some((2, 281))));
        // A stuck sensor: the position froze at sample 200 (its last reading), found at 260.
        let mut lines: Vec<String> =
            with_status(&csv_text(300), 260..300, "fault:stuck_sensor").lines().map(String::from).collect();
        freeze_y(&mut lines, 202, 0.001 * 200.0);
        let mut rec = parse(&(lines.join("\n") + "\n"));
        let note = rec.measured_only("rig.csv", false).unwrap().expect("a note");
        assert_eq!((rec.len(), rec.line_range()), (201, Some((2, 202))), "{note}");
        assert!(note.contains("99 rows from line 203 on, where the sensor's reading froze"), "{note}");
        // Held (stale) rows inside the frozen stretch stop the walk back: they are refused as such.
        let text = with_status(&with_status(&csv_text(300), 250..252, "stale"), 260..300, "fault:stuck_sensor");
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        freeze_y(&mut lines, 241, 0.001 * 240.0);
        let mut rec = parse(&(lines.join("\n") + "\n"));
        let e = rec.clone().measured_only("rig.csv", false).unwrap_err().to_string();
        assert!(e.contains("line 252, column `status`: `stale`"), "{e}");
        rec.measured_only("rig.csv", true).unwrap().expect("a note");
        assert_eq!(rec.line_range(), Some((2, 251)), "the ok stretch before the stale rows");
        // Too little before the fault.
        let mut rec = parse(&with_status(&csv_text(100), 30..100, "fault:nan_position"));
        let e = rec.measured_only("rig.csv", true).unwrap_err().to_string();
        assert!(e.contains("too short: 30 measured samples") && e.contains("fault:nan_position"), "{e}");
    }

    #[test]
    fn the_line_named_is_the_text_line_after_blank_lines() {
        // Two blank lines after each of the first five: sample k is on line k + 2 + 10 from k = 4 on.
        let text = with_status(&csv_text(200), 120..121, "stale").replacen("\n", "\n\n\n", 5);
        let e = parse(&text).measured_only("rig.csv", false).unwrap_err().to_string();
        assert!(e.contains("line 132, column `status`") && e.contains("lines 4–131 (120 samples"), "{e}");
    }

    #[test]
    fn too_short_a_stretch_gets_no_advice_to_use_it() {
        let mut rec = parse(&with_status(&csv_text(120), 40..80, "stale"));
        let e = rec.clone().measured_only("rig.csv", false).unwrap_err().to_string();
        assert!(e.contains("no stretch of `ok` rows is long enough") && !e.contains("--only-ok"), "{e}");
        assert!(e.contains("lines 2–41 (40 samples"), "the first of two equally long stretches: {e}");
        assert!(rec.measured_only("rig.csv", true).is_err());
        let e = parse(&with_status(&csv_text(100), 0..100, "stale")).measured_only("rig.csv", true).unwrap_err();
        assert!(e.to_string().contains("no row has status `ok`"), "{e}");
    }

    #[test]
    fn a_value_epa_daq_does_not_write_counts_as_not_ok() {
        // A torn last status among the host's own values.
        let e = parse(&with_status(&csv_text(100), 60..61, "o")).measured_only("rig.csv", false).unwrap_err();
        assert!(e.to_string().contains("line 62, column `status`: `o`: not a status epa daq writes"), "{e}");
    }

    #[test]
    fn a_measured_recording_and_a_foreign_status_column_are_left_as_they_are() {
        let mut all_ok = parse(&csv_text(100));
        let before = all_ok.clone();
        assert_eq!(all_ok.measured_only("rig.csv", false).unwrap(), None);
        assert_eq!(all_ok, before);
        // Someone else's `status` (1/0 flags) is an extra column like any other (DESIGN.md §5).
        let flags = with_status(&with_status(&csv_text(100), 0..100, "1"), 10..20, "0");
        let mut foreign = parse(&flags);
        assert_eq!(foreign.measured_only("rig.csv", false).unwrap(), None);
        assert_eq!(foreign.len(), 100);
    }
}
