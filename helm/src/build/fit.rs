//! Greedy piecewise-linear fitting of sampled utilities (spec §3.1 `setPDMap`,
//! `shared/bench/PROBLEMS.md` §5.3), shared by ZAIC_PEAK, ZAIC_HDG and ZAIC_Vector.
//!
//! The walk goes left to right over `u[0..n]`. A run starts at `first`; its line is set
//! by `u[first]` and the next point. A point breaks the run when it lies more than the
//! tolerance off the line, or when the local slope `u[j] − u[j−1]` has the strictly
//! opposite sign of the run's slope (so peaks are kept exactly). A broken run is
//! emitted as the chord from `first` to `j−1`; at the last index a break also emits a
//! one-point piece, which comes *before* the run in the output, as in the reference.

/// The tolerance ZAICs fit with.
pub const FIT_TOLERANCE: f64 = 0.001;

/// A fitted 1-D piece: `lo..=hi` with value `slope·x + intercept` at index `x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// First index (inclusive).
    pub lo: u32,
    /// Last index (inclusive).
    pub hi: u32,
    /// Utility per index step.
    pub slope: f64,
    /// Value at index 0.
    pub intercept: f64,
}

/// The chord through `(first, fv)` and `(last, u_last)` as a segment.
fn chord(first: usize, fv: f64, last: usize, u_last: f64) -> Segment {
    let run = (last - first) as f64;
    let slope = if run > 0.0 { (u_last - fv) / run } else { 0.0 };
    Segment {
        lo: first as u32,
        hi: last as u32,
        slope,
        intercept: fv - slope * first as f64,
    }
}

/// Fits `vals` (one value per index) with the greedy rule, appending to `out`.
/// Fewer than two values give no pieces (the reference's one-point-domain quirk).
pub fn fit_pieces_into(vals: &[f64], tol: f64, out: &mut Vec<Segment>) {
    let n = vals.len();
    let mut first = 0usize;
    let mut fv = match vals.first() {
        Some(&v) => v,
        None => return,
    };
    let mut trend = false;
    let mut m = 0.0;
    let mut b = 0.0;
    for j in 1..n {
        let xj = j as f64;
        if !trend {
            trend = true;
            m = (vals[j] - fv) / (j - first) as f64;
            b = vals[j] - m * xj;
        }
        let ext = m * xj + b;
        let mut lbreak = (ext - vals[j]).abs() > tol;
        let loc = vals[j] - vals[j - 1];
        if (loc < 0.0 && m > 0.0) || (loc > 0.0 && m < 0.0) {
            lbreak = true;
        }
        if j == n - 1 {
            if lbreak {
                out.push(Segment {
                    lo: j as u32,
                    hi: j as u32,
                    slope: 0.0,
                    intercept: vals[j],
                });
            } else {
                out.push(chord(first, fv, j, vals[j]));
            }
        }
        if lbreak {
            out.push(chord(first, fv, j - 1, vals[j - 1]));
            trend = false;
            first = j;
            fv = vals[j];
        }
    }
}

/// Fits `vals` with the greedy rule (see the module docs).
pub fn fit_pieces(vals: &[f64], tol: f64) -> Vec<Segment> {
    let mut out = Vec::new();
    fit_pieces_into(vals, tol, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tent_gives_two_pieces() {
        let v: Vec<f64> = (0..9).map(|i| 4.0 - (i as f64 - 4.0).abs()).collect();
        let s = fit_pieces(&v, FIT_TOLERANCE);
        assert_eq!(s.len(), 2);
        assert_eq!((s[0].lo, s[0].hi, s[0].slope), (0, 4, 1.0));
        assert_eq!((s[1].lo, s[1].hi, s[1].slope), (5, 8, -1.0));
        assert_eq!(s[1].intercept, 8.0);
    }

    #[test]
    fn a_last_point_break_is_stored_first() {
        let v = [0.0, 1.0, 2.0, 0.0];
        let s = fit_pieces(&v, FIT_TOLERANCE);
        assert_eq!(s.len(), 2);
        assert_eq!((s[0].lo, s[0].hi, s[0].intercept), (3, 3, 0.0));
        assert_eq!((s[1].lo, s[1].hi), (0, 2));
    }

    #[test]
    fn degenerate_inputs() {
        assert!(fit_pieces(&[], FIT_TOLERANCE).is_empty());
        assert!(fit_pieces(&[5.0], FIT_TOLERANCE).is_empty());
        let s = fit_pieces(&[5.0, 5.0], FIT_TOLERANCE);
        assert_eq!(s, vec![chord(0, 5.0, 1, 5.0)]);
    }
}
