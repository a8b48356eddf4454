//! ZAIC_SPD: a speed preference through five control points (spec §3.3), used by
//! behaviours that want a preferred speed with separate falloffs below and above it.
//!
//! Control points, skipping duplicates: `(0, min_spd_util)`, `(i_low, low_spd_util)`,
//! `(i_med, max_util)`, `(i_hgh, hgh_spd_util)`, `(N−1, max_spd_util)`, with
//! `i = round((v − low)/δ)`. Speeds are clamped into the domain and ordered
//! `low ≤ med ≤ hgh`; a low (high) speed at the domain edge takes the edge utility.
//! The points go through [`PdMapBuilder`], overlap quirk included.

use super::pdmap_builder::PdMapBuilder;
use super::{finite, one_var, round_index, BuildError};
use crate::ivp::{Domain, IvpFunction, Piece};

/// The ZAIC_SPD builder.
#[derive(Debug, Clone, PartialEq)]
pub struct ZaicSpd {
    domain: Domain,
    var: String,
    med_spd: f64,
    low_spd: f64,
    hgh_spd: f64,
    low_spd_util: f64,
    hgh_spd_util: f64,
    min_spd_util: f64,
    max_spd_util: f64,
    max_util: f64,
}

impl ZaicSpd {
    /// A builder for variable `var` of `domain`: summit at the domain low, low/high
    /// speeds at the domain edges, all utilities 0 except `max_util = 100`.
    pub fn new(domain: &Domain, var: &str) -> Result<Self, BuildError> {
        let domain = one_var(domain, var)?;
        let d = domain.dim(0);
        let (low, high) = (d.low(), d.high());
        Ok(ZaicSpd {
            domain,
            var: var.to_string(),
            med_spd: low,
            low_spd: low,
            hgh_spd: high,
            low_spd_util: 0.0,
            hgh_spd_util: 0.0,
            min_spd_util: 0.0,
            max_spd_util: 0.0,
            max_util: 100.0,
        })
    }

    /// Sets all parameters (the reference's `setParams`): speeds `med`, `low`, `hgh`
    /// (native), utilities at `low` and `hgh`, at the domain low (`min_util`) and high
    /// (`max_util`), and at the summit (`max_util_total`). Every utility must be at
    /// most `max_util_total`.
    #[allow(clippy::too_many_arguments)]
    pub fn set_params(
        &mut self,
        med: f64,
        low: f64,
        hgh: f64,
        low_util: f64,
        hgh_util: f64,
        min_util: f64,
        max_util: f64,
        max_util_total: f64,
    ) -> Result<(), BuildError> {
        let d = self.domain.dim(0);
        let clamp = |v: f64| v.clamp(d.low(), d.high());
        let med = clamp(finite("med_spd", med)?);
        let low = clamp(finite("low_spd", low)?).min(med);
        let hgh = clamp(finite("hgh_spd", hgh)?).max(med);
        let total = finite("max_util", max_util_total)?;
        for (param, v) in [
            ("low_spd_util", low_util),
            ("hgh_spd_util", hgh_util),
            ("min_spd_util", min_util),
            ("max_spd_util", max_util),
        ] {
            if finite(param, v)? > total {
                return Err(BuildError::BadParam {
                    param,
                    value: v,
                    why: "it exceeds the summit utility",
                });
            }
        }
        self.med_spd = med;
        self.low_spd = low;
        self.hgh_spd = hgh;
        self.low_spd_util = if low == d.low() { min_util } else { low_util };
        self.hgh_spd_util = if hgh == d.high() { max_util } else { hgh_util };
        self.min_spd_util = min_util;
        self.max_spd_util = max_util;
        self.max_util = total;
        Ok(())
    }

    /// The control points handed to the piece builder.
    pub fn control_points(&self) -> Vec<(u32, f64)> {
        let d = self.domain.dim(0);
        let last = d.max_index();
        let ix = |v: f64| round_index((v - d.low()) / d.delta(), last);
        let (i_low, i_med, i_hgh) = if d.delta() > 0.0 {
            (ix(self.low_spd), ix(self.med_spd), ix(self.hgh_spd))
        } else {
            (0, 0, 0)
        };
        let mut pts = Vec::with_capacity(5);
        if i_med != 0 {
            pts.push((0, self.min_spd_util));
        }
        if i_low != 0 && i_low != i_med {
            pts.push((i_low, self.low_spd_util));
        }
        pts.push((i_med, self.max_util));
        if i_hgh != i_med {
            pts.push((i_hgh, self.hgh_spd_util));
        }
        if last != i_hgh && last != i_med {
            pts.push((last, self.max_spd_util));
        }
        pts
    }

    /// The pieces (see [`PdMapBuilder::pieces`]).
    pub fn pieces(&self) -> Result<Vec<Piece>, BuildError> {
        let mut b = PdMapBuilder::new(&self.domain, &self.var)?;
        b.set_points(self.control_points());
        b.pieces()
    }

    /// The IvP function over the one-variable domain.
    pub fn extract(&self) -> Result<IvpFunction, BuildError> {
        Ok(IvpFunction::new(self.domain.clone(), self.pieces()?)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn speed() -> Domain {
        "speed:0:4:41".parse().unwrap()
    }

    #[test]
    fn five_point_speed_preference() {
        let mut z = ZaicSpd::new(&speed(), "speed").unwrap();
        z.set_params(2.0, 1.0, 3.0, 60.0, 40.0, 10.0, 5.0, 100.0)
            .unwrap();
        assert_eq!(
            z.control_points(),
            vec![(0, 10.0), (10, 60.0), (20, 100.0), (30, 40.0), (40, 5.0)]
        );
        let f = z.extract().unwrap();
        f.check_partition().unwrap();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
        assert!(close(f.eval(&[20]).unwrap(), 100.0));
        assert!(close(f.eval(&[5]).unwrap(), 35.0));
        assert!(close(f.eval(&[25]).unwrap(), 70.0));
        assert!(close(f.eval(&[40]).unwrap(), 5.0));
    }

    #[test]
    fn edges_clamping_and_errors() {
        let mut z = ZaicSpd::new(&speed(), "speed").unwrap();
        // Low speed at the domain low takes the min utility; order is enforced.
        z.set_params(9.0, 0.0, 2.0, 70.0, 30.0, 20.0, 0.0, 100.0)
            .unwrap();
        assert_eq!(z.control_points(), vec![(0, 20.0), (40, 100.0)]);
        z.extract().unwrap().check_partition().unwrap();
        z.set_params(0.0, 0.0, 4.0, 70.0, 30.0, 20.0, 0.0, 100.0)
            .unwrap();
        assert_eq!(z.control_points(), vec![(0, 100.0), (40, 0.0)]);
        // Adjacent control points go through the overlap quirk; still builds.
        z.set_params(2.0, 1.9, 2.1, 50.0, 50.0, 0.0, 0.0, 100.0)
            .unwrap();
        assert_eq!(z.pieces().unwrap().len(), 4);
        assert!(z
            .set_params(2.0, 1.0, 3.0, 150.0, 40.0, 0.0, 0.0, 100.0)
            .is_err());
        assert!(z
            .set_params(f64::NAN, 1.0, 3.0, 50.0, 40.0, 0.0, 0.0, 100.0)
            .is_err());
        assert!(ZaicSpd::new(&speed(), "course").is_err());
    }
}
