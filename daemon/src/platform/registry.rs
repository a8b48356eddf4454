//! The driver kinds a vehicle config can name (`[[driver]] kind = "..."`), and how each is
//! built from its table. Building opens nothing (so `backseat check` can validate a
//! config on a bench without the devices); a kind's own config struct, next to its driver
//! in `backseat-drivers`, rejects unknown keys.

use std::sync::Arc;

use backseat_drivers::gps::{GpsdConfig, GpsdDriver, NmeaConfig, NmeaDriver};
use backseat_drivers::Driver;

use crate::config::{ConfigError, DriverSpec};

/// Builds a driver from its `[[driver]]` table.
pub type Build = fn(&DriverSpec) -> Result<Arc<dyn Driver>, ConfigError>;

/// Every known kind, in the order `backseat check` lists them.
pub const KINDS: &[(&str, Build)] = &[
    ("dronecan", build_dronecan),
    ("vesc", build_vesc),
    ("mavlink", build_mavlink),
    ("nmea", build_nmea),
    ("gpsd", build_gpsd),
    // Vendor front seats (issue 14).
    ("heron", super::frontseat::build_heron),
    ("bluefin", super::frontseat::build_bluefin),
    ("iver", super::frontseat::build_iver),
    ("blueboat", super::frontseat::build_blueboat),
];

fn esc_config_error(
    spec: &DriverSpec,
    e: backseat_drivers::can::esc::EscConfigError,
) -> ConfigError {
    ConfigError::invalid(&spec.key(e.key), e.value, e.reason)
}

fn build_dronecan(spec: &DriverSpec) -> Result<Arc<dyn Driver>, ConfigError> {
    use backseat_drivers::can::dronecan_esc::{DroneCanEsc, RawDroneCanConfig};
    let raw: RawDroneCanConfig = parse(spec)?;
    let cfg = raw.validate().map_err(|e| esc_config_error(spec, e))?;
    Ok(Arc::new(DroneCanEsc::new(cfg)))
}

fn build_vesc(spec: &DriverSpec) -> Result<Arc<dyn Driver>, ConfigError> {
    use backseat_drivers::can::vesc::{RawVescConfig, Vesc};
    let raw: RawVescConfig = parse(spec)?;
    let cfg = raw.validate().map_err(|e| esc_config_error(spec, e))?;
    Ok(Arc::new(Vesc::new(cfg)))
}

/// `kind = "mavlink"`: an ArduPilot Rover over MAVLink (platforms spec §4).
fn build_mavlink(spec: &DriverSpec) -> Result<Arc<dyn Driver>, ConfigError> {
    let cfg: backseat_drivers::mavlink::MavlinkConfig = parse(spec)?;
    let d = backseat_drivers::mavlink::MavlinkDriver::new(&cfg)
        .map_err(|e| ConfigError::invalid(&spec.key(e.key), &spec.name, e.reason))?;
    Ok(Arc::new(d))
}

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

/// `kind = "nmea"`: an NMEA 0183 GPS/compass (serial, pty or TCP).
fn build_nmea(spec: &DriverSpec) -> Result<Arc<dyn Driver>, ConfigError> {
    let s = parse::<NmeaConfig>(spec)?
        .validate()
        .map_err(|e| ConfigError::invalid(&spec.key(e.key), e.value, e.reason))?;
    Ok(Arc::new(NmeaDriver::new(s)))
}

/// `kind = "gpsd"`: a gpsd client.
fn build_gpsd(spec: &DriverSpec) -> Result<Arc<dyn Driver>, ConfigError> {
    let s = parse::<GpsdConfig>(spec)?
        .validate()
        .map_err(|e| ConfigError::invalid(&spec.key(e.key), e.value, e.reason))?;
    Ok(Arc::new(GpsdDriver::new(s)))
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
    fn can_thruster_kinds_build_and_name_bad_keys() {
        let spec = |kind: &str, t: &str| DriverSpec {
            index: 1,
            name: "escs".into(),
            kind: kind.into(),
            navigation: true,
            table: toml::from_str(t).unwrap(),
        };
        let d = build(&spec(
            "dronecan",
            "link = \"socketcan:can0\"\nesc_indices = [0, 1]\n",
        ))
        .unwrap();
        assert_eq!(d.kind(), "dronecan");
        let d = build(&spec(
            "vesc",
            "link = \"slcan:/dev/ttyACM0:115200\"\nvesc_ids = [7]\n",
        ))
        .unwrap();
        assert_eq!(d.kind(), "vesc");
        let e = build(&spec(
            "dronecan",
            "link = \"socketcan:can0\"\nnode_id = 200\n",
        ))
        .err()
        .unwrap();
        assert_eq!(e.key(), Some("driver[1].node_id"));
        let e = build(&spec("dronecan", "link = \"socketcan:can0\"\nnodeid = 2\n"))
            .err()
            .unwrap();
        assert!(e.to_string().contains("nodeid"), "{e}");
    }

    #[test]
    fn unknown_kinds_list_the_known_ones() {
        let spec = DriverSpec {
            index: 2,
            name: "gps".into(),
            kind: "nmae".into(),
            navigation: true,
            table: toml::Table::new(),
        };
        let e = build(&spec).err().unwrap();
        assert_eq!(e.key(), Some("driver[2].kind"));
        assert!(e.to_string().contains("unknown driver kind"), "{e}");
    }

    #[test]
    fn nmea_and_gpsd_build_without_opening() {
        let spec = |kind: &str, t: &str| DriverSpec {
            index: 1,
            name: "gps".into(),
            kind: kind.into(),
            navigation: true,
            table: toml::from_str(t).unwrap(),
        };
        let d = build(&spec("nmea", "link = \"serial:/dev/does-not-exist:4800\"")).unwrap();
        assert_eq!(
            (d.kind(), d.describe()),
            ("nmea", "serial:/dev/does-not-exist:4800".into())
        );
        let e = build(&spec("nmea", "link = \"tcp:a:1\"\nchecksum = \"no\""))
            .err()
            .unwrap();
        assert_eq!(e.key(), Some("driver[1].checksum"));
        let e = build(&spec("nmea", "link = \"tcp:a:1\"\nbogus = 1"))
            .err()
            .unwrap();
        assert!(e.to_string().contains("bogus"), "{e}");
        let d = build(&spec("gpsd", "")).unwrap();
        assert_eq!(d.kind(), "gpsd");
    }
}
