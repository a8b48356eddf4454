//! The driver kinds a vehicle config can name (`[[driver]] kind = "..."`), and how each is
//! built from its table. Building opens nothing (so `backseat check` can validate a
//! config on a bench without the devices); a kind's own config struct, next to its driver
//! in `backseat-drivers`, rejects unknown keys.

use std::sync::Arc;

use backseat_drivers::Driver;

use crate::config::{ConfigError, DriverSpec};

/// Builds a driver from its `[[driver]]` table.
pub type Build = fn(&DriverSpec) -> Result<Arc<dyn Driver>, ConfigError>;

/// Every known kind, in the order `backseat check` lists them.
pub const KINDS: &[(&str, Build)] = &[
    // Vendor front seats (issue 14).
    ("heron", super::frontseat::build_heron),
    ("bluefin", super::frontseat::build_bluefin),
    ("iver", super::frontseat::build_iver),
    ("blueboat", super::frontseat::build_blueboat),
];

/// The known kinds' names.
pub fn kind_names() -> Vec<&'static str> {
    KINDS.iter().map(|(k, _)| *k).collect()
}

/// Build the driver of `spec`; an unknown kind is an error naming the known ones.
pub fn build(spec: &DriverSpec) -> Result<Arc<dyn Driver>, ConfigError> {
    match KINDS.iter().find(|(k, _)| *k == spec.kind) {
        Some((_, b)) => b(spec),
        None => Err(ConfigError::invalid(
            &spec.key("kind"),
            &spec.kind,
            format!(
                "unknown driver kind; known kinds: {}",
                if KINDS.is_empty() {
                    "(none in this build)".to_string()
                } else {
                    kind_names().join(", ")
                }
            ),
        )),
    }
}

/// A driver kind's config from its table (`T` derives `Deserialize` with
/// `deny_unknown_fields`); the error names the driver's key.
pub fn parse<T: serde::de::DeserializeOwned>(spec: &DriverSpec) -> Result<T, ConfigError> {
    toml::Value::Table(spec.table.clone())
        .try_into::<T>()
        .map_err(|e| {
            ConfigError::invalid(
                &format!("driver[{}]", spec.index),
                &spec.name,
                e.to_string(),
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_kinds_list_the_known_ones() {
        let spec = DriverSpec {
            index: 2,
            name: "gps".into(),
            kind: "nmae".into(),
            table: toml::Table::new(),
        };
        let e = build(&spec).err().unwrap();
        assert_eq!(e.key(), Some("driver[2].kind"));
        assert!(e.to_string().contains("unknown driver kind"), "{e}");
    }
}
