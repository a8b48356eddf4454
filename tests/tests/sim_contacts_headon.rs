//! Scenario (issue 15): two vehicles head-on in `backseat sim`, each with pContactMgrV20
//! and a BHV_AvoidCollision template. The contact manager turns the helm's
//! `BCM_ALERT_REQUEST` into `CONTACT_INFO` spawn strings when the other vehicle comes
//! within range; the helm spawns `avd_<other>`, which keeps the CPA above its collision
//! distance (`min_util_cpa_dist`, 12 m) and dies when the other vehicle is past and
//! beyond 1.1 × `completed_dist`. The vehicles shuttle out and back, so each meets the
//! other twice: two spawns and two deaths per vehicle (life events).
//!
//! Mission: `tests/missions/contacts/headon.{moos,bhv}`.

use std::path::PathBuf;
use std::time::Duration;

use backseat::alog::parse_record;
use backseat::sim::{self, MissionSource, SimOptions, VehicleSpec};
use backseat_e2e::manifest_dir;

const COLLISION_DISTANCE: f64 = 12.0;

fn life_events(alog: &str, bname: &str) -> Vec<(f64, String)> {
    alog.lines()
        .filter_map(parse_record)
        .filter(|r| r.var == "IVPHELM_LIFE_EVENT" && r.value.contains(&format!("bname={bname},")))
        .map(|r| (r.time, r.value.clone()))
        .collect()
}

#[test]
fn head_on_avoid_collision_spawns_per_encounter() {
    let out = std::env::temp_dir().join(format!("backseat-headon-{}", std::process::id()));
    let mut o = SimOptions::new(
        MissionSource::File(manifest_dir().join("missions/contacts/headon.moos")),
        backseat::cli::sim_helm(),
    );
    o.vehicles = vec![
        VehicleSpec::parse("abe:START_POS=x=0,y=0,heading=90,speed=0;PTS=240,0:0,0").unwrap(),
        VehicleSpec::parse("ben:START_POS=x=240,y=0,heading=270,speed=0;PTS=0,0:240,0").unwrap(),
    ];
    o.duration = Duration::from_secs(900);
    o.out_dir = Some(out.clone());
    let run = sim::run(&o, |_| {}).expect("the head-on mission runs");
    let s = &run.summary;
    let text = s.to_string();
    for v in &s.vehicles {
        assert!(v.bhv_errors.is_empty(), "{text}");
        assert_eq!(
            v.ended.as_ref().map(|e| e.1.as_str()),
            Some("MISSION=complete"),
            "{text}"
        );
    }
    let (_, _, closest, _) = s.closest.clone().expect("closest approach recorded");
    assert!(
        closest > COLLISION_DISTANCE,
        "closest approach {closest:.1} m ≤ collision distance\n{text}"
    );
    for (me, other) in [("abe", "ben"), ("ben", "abe")] {
        let path: PathBuf = out.join(format!("headon_{me}.alog"));
        let alog = std::fs::read_to_string(&path).unwrap();
        let ev = life_events(&alog, &format!("avd_{other}"));
        let kinds: Vec<&str> = ev
            .iter()
            .map(|(_, e)| {
                if e.contains("event=spawn") {
                    "spawn"
                } else if e.contains("event=death") {
                    "death"
                } else {
                    "other"
                }
            })
            .collect();
        assert_eq!(kinds, ["spawn", "death", "spawn", "death"], "{me}: {ev:?}");
        assert!(
            ev[0].1.contains("seed=name=") && ev[0].1.contains(&format!("contact={other}")),
            "{ev:?}"
        );
        assert!(ev[1].1.contains("post_mortem=rng="), "{ev:?}");
        // The helm asked the contact manager for the alert, and the manager alerted.
        assert!(alog.contains("BCM_ALERT_REQUEST"), "{me}: no alert request");
        assert!(
            alog.lines()
                .filter_map(parse_record)
                .any(|r| r.var == "CONTACT_INFO" && r.value.contains(&format!("contact={other}"))),
            "{me}: no CONTACT_INFO"
        );
    }
    std::fs::remove_dir_all(&out).ok();
}
