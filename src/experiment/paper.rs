//! The founding paper's published figures (section 4, Tables 1–4), kept as the reference that
//! `epa experiment` prints *beside* its own results. They are never used as results.

/// One published row: rise time s, settling time s, steady-state error mm, overshoot %.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperRow {
    pub rise_s: f64,
    pub settling_s: f64,
    pub sse_mm: f64,
    pub overshoot_pct: f64,
}

const fn row(rise_s: f64, settling_s: f64, sse_mm: f64, overshoot_pct: f64) -> PaperRow {
    PaperRow { rise_s, settling_s, sse_mm, overshoot_pct }
}

/// The loads of the paper's sweep (kg). The text says 13.5 kg once; the tables say 13.4 kg.
pub const LOADS_KG: [f64; 5] = [3.1, 5.2, 8.2, 13.4, 23.5];
/// The step distances of the sweep (mm).
pub const DISTANCES_MM: [f64; 4] = [25.0, 50.0, 100.0, 200.0];

/// Tables 1–4 (FFIDZ), indexed `[distance][load]` in the order of [`DISTANCES_MM`] × [`LOADS_KG`].
/// (Table 1's 23.5 kg rise time reads 0.8 s in the extracted text, larger than its settling time;
/// it is kept as printed.)
pub const SWEEP: [[PaperRow; 5]; 4] = [
    [
        row(0.24, 0.51, 0.67, 0.0),
        row(0.23, 0.66, 0.99, 0.0),
        row(0.18, 0.61, 0.48, 0.0),
        row(0.17, 0.49, 0.97, 0.0),
        row(0.8, 0.49, 0.59, 16.0),
    ],
    [
        row(0.30, 0.72, 1.04, 0.0),
        row(0.32, 0.54, 0.48, 0.0),
        row(0.37, 0.69, 0.81, 0.0),
        row(0.26, 0.69, 0.81, 0.0),
        row(0.19, 0.70, 3.01, 12.0),
    ],
    [
        row(0.41, 0.78, 0.46, 0.0),
        row(0.41, 0.82, 0.46, 0.0),
        row(0.44, 0.82, 0.81, 0.0),
        row(0.48, 0.82, 0.81, 2.7),
        row(0.21, 1.55, 3.01, 16.9),
    ],
    [
        row(0.34, 0.81, 0.51, 0.0),
        row(0.50, 0.86, 0.77, 0.0),
        row(0.50, 1.04, 1.43, 0.0),
        row(0.52, 1.05, 1.13, 0.0),
        row(0.54, 1.04, 1.33, 3.05),
    ],
];

/// Section 4.1, the 100 mm comparison. Published directly: FFIDZ sse 0.46 mm, rise 0.21 s, settling
/// 0.49 s; NGIDZ sse 2.43 mm; FFIDZ improves sse by 96.9 % vs PP and 81.1 % vs NGIDZ, rise by 63.5 %
/// and settling by 42.2 % vs NGIDZ. The other entries are *derived* from those percentages
/// (`None` = not published).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperComparison {
    pub rise_s: Option<f64>,
    pub settling_s: Option<f64>,
    pub sse_mm: Option<f64>,
}

pub const COMPARISON_FFIDZ: PaperComparison =
    PaperComparison { rise_s: Some(0.21), settling_s: Some(0.49), sse_mm: Some(0.46) };
/// Rise and settling derived from the 63.5 % / 42.2 % reductions: 0.21/(1−0.635), 0.49/(1−0.422).
pub const COMPARISON_NGIDZ: PaperComparison =
    PaperComparison { rise_s: Some(0.21 / (1.0 - 0.635)), settling_s: Some(0.49 / (1.0 - 0.422)), sse_mm: Some(2.43) };
/// sse derived from the 96.9 % reduction: 0.46/(1−0.969).
pub const COMPARISON_PP: PaperComparison =
    PaperComparison { rise_s: None, settling_s: None, sse_mm: Some(0.46 / (1.0 - 0.969)) };

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn published_percentages_are_consistent_with_the_published_errors() {
        // The paper's 81.1 % reduction from NGIDZ's 2.43 mm must give FFIDZ's 0.46 mm (to its
        // rounding): a transcription error in either constant fails here.
        let (ffidz, ngidz) = (COMPARISON_FFIDZ.sse_mm.unwrap(), COMPARISON_NGIDZ.sse_mm.unwrap());
        assert!((ngidz * (1.0 - 0.811) - ffidz).abs() < 0.01, "{ngidz} mm × 0.189 vs {ffidz} mm");
        // The comparison's FFIDZ error is Table 3's (100 mm) minimum, 0.46 mm, as the text says.
        let table_min = SWEEP[2].iter().map(|r| r.sse_mm).fold(f64::INFINITY, f64::min);
        assert!((table_min - ffidz).abs() < 1e-12, "{table_min} vs {ffidz}");
    }
}
