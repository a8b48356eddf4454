//! Contact behaviours through the whole pure stack: two vehicles, each with a helm and
//! a contact manager core, point-mass dynamics and node reports relayed between them
//! (spec §7.2, §8.6, §10). Both helms run a BHV_AvoidCollision template; the managers
//! turn the helms' `BCM_ALERT_REQUEST`s into `CONTACT_INFO` spawn strings. The
//! vehicles cross head-on twice (with the avoidance switched off they collide); the
//! test checks the CPA stays above the collision
//! distance, and that each encounter spawns `avd_<other>` and kills it afterwards
//! (life events with the `rng=..#bng=..` post-mortem).

use backseat_helm::contacts::ContactManager;
use backseat_helm::engine::posts::value_text;
use backseat_helm::engine::{Helm, HelmConfig, Mail, Output};
use backseat_helm::logic::Value;
use backseat_helm::mission::parse_bhv;

const BHV: &str = r#"
initialize DEPLOY = true
initialize GO = east

Behavior = BHV_Waypoint
{
  name      = east
  pwt       = 100
  condition = GO = east
  endflag   = GO = west
  speed     = 2
  radius    = 4
  points    = 200,0
  perpetual = true
  updates   = WPT_E
}

Behavior = BHV_Waypoint
{
  name      = west
  pwt       = 100
  condition = GO = west
  endflag   = GO = east
  speed     = 2
  radius    = 4
  points    = 0,0
  perpetual = true
}

Behavior = BHV_AvoidCollision
{
  name       = avd_
  pwt        = 300
  updates    = CONTACT_INFO
  templating = spawn
  contact    = to-be-set
  on_no_contact_ok = true
  pwt_outer_dist = 60
  pwt_inner_dist = 20
  completed_dist = 70
  min_util_cpa_dist = 12
  max_util_cpa_dist = 30
  pwt_grade = linear
  post_per_contact_info = true
}
"#;

const CMGR: &[(&str, &str)] = &[
    ("contact_max_age", "20"),
    (
        "alert",
        "id=avd_,var=CONTACT_INFO,val=\"name=$[VNAME]#contact=$[VNAME]\"",
    ),
];

struct Vehicle {
    name: String,
    helm: Helm,
    cmgr: ContactManager,
    x: f64,
    y: f64,
    hdg: f64,
    spd: f64,
    inbox: Vec<Mail>,
    life: Vec<String>,
}

impl Vehicle {
    fn new(name: &str, x: f64, y: f64, hdg: f64, swap: bool) -> Vehicle {
        let cfg = HelmConfig::from_params(
            name,
            &[
                ("domain".into(), "course:0:359:360".into()),
                ("domain".into(), "speed:0:3:31".into()),
            ],
        );
        let text = if swap {
            BHV.replace("initialize GO = east", "initialize GO = west")
        } else {
            BHV.to_string()
        };
        let helm = Helm::new(cfg, parse_bhv(&text, "t.bhv").unwrap()).unwrap();
        let lines: Vec<(String, String)> = CMGR
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let (cmgr, w) = ContactManager::new(name, &lines);
        assert!(w.is_empty(), "{w:?}");
        Vehicle {
            name: name.to_string(),
            helm,
            cmgr,
            x,
            y,
            hdg,
            spd: 0.0,
            inbox: vec![Mail::new("MOOS_MANUAL_OVERRIDE", "false", 0.0)],
            life: Vec::new(),
        }
    }

    fn report(&self, t: f64) -> String {
        format!(
            "NAME={},X={:.2},Y={:.2},SPD={:.2},HDG={:.1},TIME={t:.2},TYPE=kayak",
            self.name, self.x, self.y, self.spd, self.hdg
        )
    }

    fn nav(&self, t: f64) -> Vec<Mail> {
        vec![
            Mail::new("NAV_X", self.x, t),
            Mail::new("NAV_Y", self.y, t),
            Mail::new("NAV_HEADING", self.hdg, t),
            Mail::new("NAV_SPEED", self.spd, t),
        ]
    }

    /// One 0.25 s step: the contact manager ticks (its posts go to the helm), the helm
    /// ticks, the vehicle moves toward the desired heading and speed.
    fn step(&mut self, t: f64, other_report: Option<&str>) {
        for m in self.nav(t) {
            self.cmgr.on_mail(&m.var, &m.value, "sim");
        }
        if let Some(r) = other_report {
            self.cmgr
                .on_mail("NODE_REPORT", &Value::Str(r.to_string()), "relay");
            self.inbox.push(Mail::new("NODE_REPORT", r, t));
        }
        for p in self.cmgr.iterate(t) {
            self.inbox.push(Mail::new(&p.var, p.value, t));
        }
        let mut mail = std::mem::take(&mut self.inbox);
        mail.extend(self.nav(t));
        let out: Output = self.helm.tick(t, &mail);
        for p in &out.posts {
            match (p.var.as_str(), &p.value) {
                ("DESIRED_HEADING", Value::Double(h)) => {
                    let d = (h - self.hdg + 540.0).rem_euclid(360.0) - 180.0;
                    self.hdg = (self.hdg + d.clamp(-5.0, 5.0)).rem_euclid(360.0);
                }
                ("DESIRED_SPEED", Value::Double(s)) => self.spd = *s,
                ("BCM_ALERT_REQUEST", v) => {
                    self.cmgr.on_mail("BCM_ALERT_REQUEST", v, "pHelmIvP");
                }
                ("IVPHELM_STATE", v) => self.cmgr.on_mail("IVPHELM_STATE", v, "pHelmIvP"),
                ("IVPHELM_LIFE_EVENT", v) => self.life.push(value_text(v)),
                _ => {}
            }
            // The helm's own posts come back to it (the MOOSDB echo, quirk §14.27).
            if matches!(p.var.as_str(), "GO") {
                self.inbox.push(Mail::new(&p.var, p.value.clone(), t));
            }
        }
        let r = self.hdg.to_radians();
        self.x += self.spd * 0.25 * r.sin();
        self.y += self.spd * 0.25 * r.cos();
    }
}

#[test]
fn head_on_encounters_spawn_avoid_and_die() {
    // abe at the west end heading east, ben at the east end heading west, on the same
    // line: head-on.
    let mut abe = Vehicle::new("abe", 0.0, 0.0, 90.0, false);
    let mut ben = Vehicle::new("ben", 200.0, 0.0, 270.0, true);
    let mut min_range = f64::INFINITY;
    let mut t = 0.0;
    let mut k = 0u32;
    while t < 200.0 {
        // Node reports at 2 Hz, exchanged before the step.
        let (ra, rb) = if k % 2 == 0 {
            (Some(abe.report(t)), Some(ben.report(t)))
        } else {
            (None, None)
        };
        abe.step(t, rb.as_deref());
        ben.step(t, ra.as_deref());
        if t > 5.0 {
            min_range = min_range.min((abe.x - ben.x).hypot(abe.y - ben.y));
        }
        t += 0.25;
        k += 1;
    }
    eprintln!("closest approach {min_range:.1} m");
    assert!(min_range > 12.0, "closest approach {min_range:.1} m");
    for (v, other) in [(&abe, "ben"), (&ben, "abe")] {
        let spawns: Vec<&String> = v
            .life
            .iter()
            .filter(|e| e.contains(&format!("bname=avd_{other},")) && e.contains("event=spawn"))
            .collect();
        let deaths: Vec<&String> = v
            .life
            .iter()
            .filter(|e| e.contains(&format!("bname=avd_{other},")) && e.contains("event=death"))
            .collect();
        assert!(spawns.len() >= 2, "{}: {:?}", v.name, v.life);
        assert!(deaths.len() >= 2, "{}: {:?}", v.name, v.life);
        assert!(
            deaths.iter().all(|d| d.contains("post_mortem=rng=")),
            "{deaths:?}"
        );
        assert!(spawns[0].contains("seed=name="), "{}", spawns[0]);
    }
}
