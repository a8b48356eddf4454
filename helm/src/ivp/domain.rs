//! Decision domains: ordered, named, discretised decision variables (spec §1.1).
//!
//! A [`Domain`] is what MOOS-IvP calls an `IvPDomain`: a list of dimensions such as
//! `course:0:359:360` or `speed:0:4:41`. Everything downstream (pieces, grids, the
//! solver) works in *index space*; a dimension only converts between an integer index
//! and its native value. Dimension order matters: it fixes the order of coordinates in
//! every box, and therefore the solver's enumeration order.

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use super::IvpError;

/// How [`Dim::index_of`] maps a native value that falls between two grid points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Snap {
    /// The grid point at or below the value.
    Floor,
    /// The grid point at or above the value.
    Ceil,
    /// The nearest grid point; exact halves go up, as the reference does.
    Nearest,
}

/// One discretised decision variable: `points` evenly spaced values from `low` to `high`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dim {
    /// Shared: domains are copied into every function and sub-problem, and a copy
    /// then costs no string allocation.
    name: Arc<str>,
    low: f64,
    high: f64,
    points: u32,
}

impl Dim {
    /// A dimension, checked as the reference's `addDomain` checks it: `low ≤ high`,
    /// at least one point, and a single point only when `low == high`.
    pub fn new(name: &str, low: f64, high: f64, points: u32) -> Result<Self, IvpError> {
        let bad = |why: &str| IvpError::BadDimension {
            name: name.to_string(),
            why: why.to_string(),
        };
        if name.is_empty() {
            return Err(bad("the name is empty"));
        }
        if !low.is_finite() || !high.is_finite() {
            return Err(bad("low and high must be finite numbers"));
        }
        if low > high {
            return Err(bad("low is greater than high"));
        }
        if points < 1 {
            return Err(bad("it needs at least one point"));
        }
        if points == 1 && low != high {
            return Err(bad("a single point needs low == high"));
        }
        Ok(Dim {
            name: Arc::from(name),
            low,
            high,
            points,
        })
    }

    /// The variable's name, e.g. `course`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The native value of index 0.
    pub fn low(&self) -> f64 {
        self.low
    }

    /// The native value of the last index.
    pub fn high(&self) -> f64 {
        self.high
    }

    /// The number of grid points (indices `0..points`).
    pub fn points(&self) -> u32 {
        self.points
    }

    /// The highest valid index, `points - 1`.
    pub fn max_index(&self) -> u32 {
        self.points - 1
    }

    /// The spacing between neighbouring grid points (0 for a one-point dimension).
    pub fn delta(&self) -> f64 {
        if self.points <= 1 {
            0.0
        } else {
            (self.high - self.low) / f64::from(self.points - 1)
        }
    }

    /// The native value of index `i`: `low + i·delta`. Out of range gives 0, as the
    /// reference's `getVal` does.
    pub fn value(&self, i: u32) -> f64 {
        if i >= self.points {
            return 0.0;
        }
        self.low + self.delta() * f64::from(i)
    }

    /// The index of native value `val`, clamped to the domain.
    pub fn index_of(&self, val: f64, snap: Snap) -> u32 {
        if val.is_nan() || val <= self.low {
            return 0;
        }
        if val >= self.high {
            return self.max_index();
        }
        let delta = self.delta();
        let raw = match snap {
            Snap::Floor => ((val - self.low) / delta).floor(),
            Snap::Ceil => ((val - self.low) / delta).ceil(),
            Snap::Nearest => ((val - delta / 2.0 - self.low) / delta).ceil(),
        };
        // raw is finite and ≥ 0 here because low < val < high and delta > 0.
        (raw.max(0.0) as u32).min(self.max_index())
    }
}

impl fmt::Display for Dim {
    /// `name,low,high,points`, the per-dimension form of `IVPHELM_DOMAIN`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{},{},{},{}",
            self.name, self.low, self.high, self.points
        )
    }
}

/// A dimension as configured in a helm's `domain = ...` line (spec §1.1).
#[derive(Debug, Clone, PartialEq)]
pub struct DimSpec {
    /// The dimension itself.
    pub dim: Dim,
    /// `true` when the line ends in `:optional`: the helm need not decide this variable.
    pub optional: bool,
}

impl FromStr for DimSpec {
    type Err = IvpError;

    /// Parses `name:low:high:points[:optional]`, with commas accepted in place of colons
    /// and `delta=D` accepted in place of the point count.
    fn from_str(s: &str) -> Result<Self, IvpError> {
        let bad = |why: &str| IvpError::BadDomainSpec {
            spec: s.to_string(),
            why: why.to_string(),
        };
        let fields: Vec<&str> = s.split([':', ',']).map(str::trim).collect();
        if fields.len() < 4 || fields.len() > 5 {
            return Err(bad("expected name:low:high:points[:optional]"));
        }
        let optional = match fields.get(4) {
            None => false,
            Some(f) if f.eq_ignore_ascii_case("optional") => true,
            Some(_) => return Err(bad("the fifth field may only be `optional`")),
        };
        let num = |f: &str, what: &str| {
            f.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(&format!("{what} `{f}` is not a number")))
        };
        let low = num(fields[1], "low")?;
        let high = num(fields[2], "high")?;
        let range = high - low;
        let points = if let Some(d) = fields[3].strip_prefix("delta=") {
            let delta = num(d, "delta")?;
            if range == 0.0 {
                1
            } else if delta > 0.0 && delta <= range {
                (range / delta + 1.0).floor() as u32
            } else {
                return Err(bad("delta must be in (0, high-low]"));
            }
        } else {
            fields[3]
                .parse::<u32>()
                .map_err(|_| bad(&format!("points `{}` is not a count", fields[3])))?
        };
        let dim = Dim::new(fields[0], low, high, points)?;
        Ok(DimSpec { dim, optional })
    }
}

/// An ordered list of uniquely named dimensions.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Domain {
    dims: Vec<Dim>,
}

impl Domain {
    /// An empty domain.
    pub fn new() -> Self {
        Domain::default()
    }

    /// Appends a dimension; fails on a duplicate name or an invalid dimension.
    pub fn add(&mut self, name: &str, low: f64, high: f64, points: u32) -> Result<(), IvpError> {
        self.push(Dim::new(name, low, high, points)?)
    }

    /// Appends an already checked dimension; fails on a duplicate name.
    pub fn push(&mut self, dim: Dim) -> Result<(), IvpError> {
        if self.index(dim.name()).is_some() {
            return Err(IvpError::DuplicateDimension(dim.name.to_string()));
        }
        self.dims.push(dim);
        Ok(())
    }

    /// A domain from dimensions, in order.
    pub fn from_dims(dims: impl IntoIterator<Item = Dim>) -> Result<Self, IvpError> {
        let mut d = Domain::new();
        for dim in dims {
            d.push(dim)?;
        }
        Ok(d)
    }

    /// The number of dimensions.
    pub fn len(&self) -> usize {
        self.dims.len()
    }

    /// `true` when there are no dimensions.
    pub fn is_empty(&self) -> bool {
        self.dims.is_empty()
    }

    /// The dimensions in order.
    pub fn dims(&self) -> &[Dim] {
        &self.dims
    }

    /// Dimension `i`.
    pub fn dim(&self, i: usize) -> &Dim {
        &self.dims[i]
    }

    /// The position of the dimension called `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.dims.iter().position(|d| &*d.name == name)
    }

    /// The dimension called `name`.
    pub fn get(&self, name: &str) -> Option<&Dim> {
        self.dims.iter().find(|d| &*d.name == name)
    }

    /// The number of points of the whole grid (product over dimensions), saturating.
    pub fn size(&self) -> u64 {
        self.dims
            .iter()
            .fold(1u64, |acc, d| acc.saturating_mul(u64::from(d.points)))
    }

    /// The sub-domain with the named variables in the given order, or `None` if one is
    /// missing (the reference's `subDomain` returns an empty domain in that case).
    pub fn sub_domain(&self, names: &[&str]) -> Option<Domain> {
        let mut out = Domain::new();
        for n in names {
            out.push(self.get(n)?.clone()).ok()?;
        }
        Some(out)
    }
}

impl FromStr for Domain {
    type Err = IvpError;

    /// Parses one or more dimension specs separated by `;` or whitespace, e.g.
    /// `course:0:359:360 speed:0:4:41`. Optional markers are not allowed here.
    fn from_str(s: &str) -> Result<Self, IvpError> {
        let mut d = Domain::new();
        for part in s.split([';', ' ', '\t', '\n']).filter(|p| !p.is_empty()) {
            let spec: DimSpec = part.parse()?;
            if spec.optional {
                return Err(IvpError::BadDomainSpec {
                    spec: part.to_string(),
                    why: "`optional` belongs to helm configuration, not to a domain".into(),
                });
            }
            d.push(spec.dim)?;
        }
        Ok(d)
    }
}

impl fmt::Display for Domain {
    /// The `IVPHELM_DOMAIN` form: `speed,0,4,41:course,0,359,360`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.dims.iter().enumerate() {
            if i > 0 {
                f.write_str(":")?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_lookup_matches_the_spec_example() {
        let x = Dim::new("x", 0.0, 20.0, 41).unwrap();
        assert_eq!(x.index_of(2.1, Snap::Floor), 4);
        assert_eq!(x.index_of(2.1, Snap::Ceil), 5);
        assert_eq!(x.index_of(2.1, Snap::Nearest), 4);
        assert_eq!(x.index_of(-3.0, Snap::Nearest), 0);
        assert_eq!(x.index_of(99.0, Snap::Floor), 40);
        assert_eq!(x.value(4), 2.0);
        assert_eq!(x.value(41), 0.0);
    }

    #[test]
    fn dimension_checks() {
        assert!(Dim::new("a", 1.0, 0.0, 3).is_err());
        assert!(Dim::new("a", 0.0, 1.0, 0).is_err());
        assert!(Dim::new("a", 0.0, 1.0, 1).is_err());
        assert!(Dim::new("a", 2.0, 2.0, 1).is_ok());
        let mut d = Domain::new();
        d.add("course", 0.0, 359.0, 360).unwrap();
        assert!(matches!(
            d.add("course", 0.0, 1.0, 2),
            Err(IvpError::DuplicateDimension(_))
        ));
    }

    #[test]
    fn parses_helm_domain_lines() {
        let s: DimSpec = "speed:0:4:delta=0.1".parse().unwrap();
        assert_eq!(s.dim.points(), 41);
        let s: DimSpec = "depth,0,199,200,optional".parse().unwrap();
        assert!(s.optional);
        assert_eq!(s.dim.points(), 200);
        assert!("speed:0:4".parse::<DimSpec>().is_err());
        assert!("speed:0:4:x".parse::<DimSpec>().is_err());
        assert!("speed:0:4:delta=9".parse::<DimSpec>().is_err());
        let d: Domain = "course:0:359:360 speed:0:4:41".parse().unwrap();
        assert_eq!(d.to_string(), "course,0,359,360:speed,0,4,41");
        assert_eq!(d.size(), 360 * 41);
        assert_eq!(d.sub_domain(&["speed"]).unwrap().len(), 1);
        assert!(d.sub_domain(&["depth"]).is_none());
    }
}
