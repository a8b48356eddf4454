//! Contact exclusion filters: match/ignore by name, group, type and region, shared by
//! the contact manager (global and per-alert filters) and the contact behaviours (spec
//! §5.4, §10.1, §10.2; MOOS-IvP `ExFilterSet`).
//!
//! Names, groups and types are given as `a,b` or `{a,b}` and stored lower-case; a name
//! (group, type) cannot be both matched and ignored — adding it to the other list is
//! refused. A contact passes when, for each kind, it is in the match list (if there is
//! one) and not in the ignore list; with `strict_ignore` (default true) and an ignore
//! list, an empty name/group/type fails. Regions are convex polygons: with match regions
//! the contact must be inside one; inside any ignore region it fails.
//!
//! Quirk kept from the reference: the contact's group and type are compared as
//! reported, not lower-cased (only the name is lower-cased before the check), so a
//! report with `GROUP=Blue` does not match `match_group = blue`.

use std::collections::BTreeSet;

use crate::geometry::format::parse_polygon;
use crate::geometry::{fmt_num, XYPolygon};

/// A set of match/ignore filters.
#[derive(Debug, Clone, PartialEq)]
pub struct ExFilterSet {
    match_names: BTreeSet<String>,
    ignore_names: BTreeSet<String>,
    match_groups: BTreeSet<String>,
    ignore_groups: BTreeSet<String>,
    match_types: BTreeSet<String>,
    ignore_types: BTreeSet<String>,
    match_regions: Vec<XYPolygon>,
    ignore_regions: Vec<XYPolygon>,
    strict_ignore: bool,
    /// Ownship group (informational).
    pub ownship_group: String,
    /// Ownship type (informational).
    pub ownship_type: String,
}

impl Default for ExFilterSet {
    fn default() -> Self {
        ExFilterSet {
            match_names: BTreeSet::new(),
            ignore_names: BTreeSet::new(),
            match_groups: BTreeSet::new(),
            ignore_groups: BTreeSet::new(),
            match_types: BTreeSet::new(),
            ignore_types: BTreeSet::new(),
            match_regions: Vec::new(),
            ignore_regions: Vec::new(),
            strict_ignore: true,
            ownship_group: String::new(),
            ownship_type: String::new(),
        }
    }
}

/// Which list a filter entry goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterKind {
    /// Vehicle names.
    Name,
    /// Groups.
    Group,
    /// Vehicle types.
    Type,
}

fn items(value: &str) -> Vec<String> {
    let v = value.trim().to_lowercase();
    let v = v.strip_prefix('{').unwrap_or(&v);
    let v = v.strip_suffix('}').unwrap_or(v);
    v.split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

impl ExFilterSet {
    /// An empty filter set (everything passes).
    pub fn new() -> Self {
        Self::default()
    }

    fn lists(&mut self, kind: FilterKind) -> (&mut BTreeSet<String>, &mut BTreeSet<String>) {
        match kind {
            FilterKind::Name => (&mut self.match_names, &mut self.ignore_names),
            FilterKind::Group => (&mut self.match_groups, &mut self.ignore_groups),
            FilterKind::Type => (&mut self.match_types, &mut self.ignore_types),
        }
    }

    /// Adds `a,b` / `{a,b}` to the match list of `kind`; false if one of them is
    /// already ignored (the others are still added) or none is given.
    pub fn add_match(&mut self, kind: FilterKind, value: &str) -> bool {
        let its = items(value);
        let (m, i) = self.lists(kind);
        let mut ok = !its.is_empty();
        for v in its {
            if i.contains(&v) {
                ok = false;
            } else {
                m.insert(v);
            }
        }
        ok
    }

    /// Adds to the ignore list of `kind`; false if one is already matched or none given.
    pub fn add_ignore(&mut self, kind: FilterKind, value: &str) -> bool {
        let its = items(value);
        let (m, i) = self.lists(kind);
        let mut ok = !its.is_empty();
        for v in its {
            if m.contains(&v) {
                ok = false;
            } else {
                i.insert(v);
            }
        }
        ok
    }

    /// Adds a match region (a convex polygon spec); false if it does not parse or is
    /// not convex.
    pub fn add_match_region(&mut self, spec: &str) -> bool {
        match parse_polygon(spec) {
            Ok(p) if p.is_convex() => {
                self.match_regions.push(p);
                true
            }
            _ => false,
        }
    }

    /// Adds an ignore region (a convex polygon spec).
    pub fn add_ignore_region(&mut self, spec: &str) -> bool {
        match parse_polygon(spec) {
            Ok(p) if p.is_convex() => {
                self.ignore_regions.push(p);
                true
            }
            _ => false,
        }
    }

    /// Sets `strict_ignore` from `true`/`false`.
    pub fn set_strict_ignore(&mut self, value: &str) -> bool {
        match crate::behaviors::parse_bool(value) {
            Some(b) => {
                self.strict_ignore = b;
                true
            }
            None => false,
        }
    }

    /// Applies one filter parameter (`match_name`, `ignore_group`, `match_region`,
    /// `strict_ignore`, ...). `None` if `param` is not a filter parameter, else whether
    /// the value was accepted.
    pub fn set_param(&mut self, param: &str, value: &str) -> Option<bool> {
        Some(match param {
            "match_name" => self.add_match(FilterKind::Name, value),
            "ignore_name" => self.add_ignore(FilterKind::Name, value),
            "match_group" => self.add_match(FilterKind::Group, value),
            "ignore_group" => self.add_ignore(FilterKind::Group, value),
            "match_type" => self.add_match(FilterKind::Type, value),
            "ignore_type" => self.add_ignore(FilterKind::Type, value),
            "match_region" => self.add_match_region(value),
            "ignore_region" => self.add_ignore_region(value),
            "strict_ignore" => self.set_strict_ignore(value),
            _ => return None,
        })
    }

    /// True if nothing is configured.
    pub fn is_empty(&self) -> bool {
        self.match_names.is_empty()
            && self.ignore_names.is_empty()
            && self.match_groups.is_empty()
            && self.ignore_groups.is_empty()
            && self.match_types.is_empty()
            && self.ignore_types.is_empty()
            && self.match_regions.is_empty()
            && self.ignore_regions.is_empty()
    }

    fn check(&self, m: &BTreeSet<String>, i: &BTreeSet<String>, v: &str) -> bool {
        if !m.is_empty() && !m.contains(v) {
            return false;
        }
        if !i.is_empty() && ((self.strict_ignore && v.is_empty()) || i.contains(v)) {
            return false;
        }
        true
    }

    /// The name filters (the name is lower-cased first).
    pub fn check_name(&self, name: &str) -> bool {
        self.check(&self.match_names, &self.ignore_names, &name.to_lowercase())
    }

    /// The group filters (group compared as given).
    pub fn check_group(&self, group: &str) -> bool {
        self.check(&self.match_groups, &self.ignore_groups, group)
    }

    /// The type filters (type compared as given).
    pub fn check_type(&self, vtype: &str) -> bool {
        self.check(&self.match_types, &self.ignore_types, vtype)
    }

    /// The region filters for a contact at `(x, y)`.
    pub fn check_region(&self, x: f64, y: f64) -> bool {
        if !self.match_regions.is_empty() && !self.match_regions.iter().any(|p| p.contains(x, y)) {
            return false;
        }
        !self.ignore_regions.iter().any(|p| p.contains(x, y))
    }

    /// All filters for a contact.
    pub fn check_all(&self, name: &str, group: &str, vtype: &str, x: f64, y: f64) -> bool {
        self.check_group(group)
            && self.check_name(name)
            && self.check_type(vtype)
            && self.check_region(x, y)
    }

    /// The summary appended to alert requests: `ignore_group=g, match_group=g,
    /// ignore_name=n, ..., ignore_region=pts={..}, match_region=pts={..}` and
    /// `strict_ignore=..` when ignore groups or types exist; empty without filters.
    pub fn summary(&self) -> String {
        let mut parts: Vec<String> = Vec::new();
        for (k, set) in [
            ("ignore_group", &self.ignore_groups),
            ("match_group", &self.match_groups),
            ("ignore_name", &self.ignore_names),
            ("match_name", &self.match_names),
            ("ignore_type", &self.ignore_types),
            ("match_type", &self.match_types),
        ] {
            parts.extend(set.iter().map(|v| format!("{k}={v}")));
        }
        for (k, regs) in [
            ("ignore_region", &self.ignore_regions),
            ("match_region", &self.match_regions),
        ] {
            for p in regs {
                let pts: Vec<String> = p
                    .vertices()
                    .iter()
                    .map(|v| format!("{},{}", fmt_num(v.x, 2), fmt_num(v.y, 2)))
                    .collect();
                parts.push(format!("{k}=pts={{{}}}", pts.join(":")));
            }
        }
        if !self.ignore_types.is_empty() || !self.ignore_groups.is_empty() {
            parts.push(format!("strict_ignore={}", self.strict_ignore));
        }
        parts.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn match_and_ignore() {
        let mut f = ExFilterSet::new();
        assert!(f.check_all("", "", "", 0.0, 0.0), "empty set passes all");
        assert!(f.add_match(FilterKind::Name, "{Abe,ben}"));
        assert!(
            !f.add_ignore(FilterKind::Name, "abe,cal"),
            "abe already matched"
        );
        assert!(f.check_name("ABE"));
        assert!(!f.check_name("dan"));
        assert!(f.add_ignore(FilterKind::Group, "red"));
        assert!(!f.check_group(""), "strict ignore rejects an empty group");
        assert!(f.set_strict_ignore("false"));
        assert!(f.check_group(""));
        assert!(!f.check_group("red"));
        assert!(f.add_match(FilterKind::Type, "kayak"));
        assert!(!f.check_type("Kayak"), "type compared as reported");
        assert!(f.check_type("kayak"));
        assert_eq!(
            f.summary(),
            "ignore_group=red, ignore_name=cal, match_name=abe, match_name=ben, match_type=kayak, \
             strict_ignore=false"
        );
        assert_eq!(f.set_param("bogus", "x"), None);
        assert_eq!(f.set_param("match_group", ""), Some(false));
    }

    #[test]
    fn regions() {
        let mut f = ExFilterSet::new();
        assert!(
            !f.add_match_region("pts={0,0:10,10:10,0:0,10}"),
            "not convex"
        );
        assert!(f.add_match_region("pts={0,0:10,0:10,10:0,10}"));
        assert!(f.add_ignore_region("pts={4,4:6,4:6,6:4,6}"));
        assert!(f.check_region(1.0, 1.0));
        assert!(!f.check_region(5.0, 5.0));
        assert!(!f.check_region(20.0, 1.0));
        assert!(f
            .summary()
            .contains("match_region=pts={0,0:10,0:10,10:0,10}"));
    }
}
