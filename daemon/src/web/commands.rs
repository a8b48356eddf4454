//! What the page may ask of the server, and the command buttons it shows (spec
//! §12.10.5): pMarineViewer's `button_one` … `button_four` and `action` entries, read from
//! the mission's `ProcessConfig = pMarineViewer` block, and the all-stop that is always
//! there.
//!
//! Button syntax, as pMarineViewer reads it: `button_one = LABEL # VAR=VAL # VAR=VAL`;
//! each `#` part with no `=` is the label, the others are posts, and further lines of the
//! same button add posts. `action = [MENU_KEY=key #] VAR=VAL # ...` (and `action+`, the
//! same with a menu divider after it) is an entry of the action menu: entries with the
//! same `MENU_KEY` are one entry posting all their pairs. A value that is a number is
//! posted as a double, as pMarineViewer does, anything else as a string.
//!
//! **All-stop** posts `MOOS_MANUAL_OVERRIDE=true` to every vehicle. The helm then parks
//! (spec §4.9: PARK, all-stop `ManualOverride`, `DESIRED_*` = 0 once), and the platform
//! adapter stops every thruster at once whatever the helm does (`platform::adapter`: a
//! manual override gates all setpoints to stop). `DEPLOY` is left as it was, so the
//! mission resumes where it was with `MOOS_MANUAL_OVERRIDE=false` (s1_alpha's DEPLOY
//! button posts both).
//!
//! Messages from the page are JSON, one per WebSocket text message, parsed with serde into
//! [`ClientMsg`] (unknown or malformed messages are an error reply, never a panic).

use serde::Deserialize;

use backseat_helm::mission::ProcessConfig;

/// The all-stop's posts.
pub const ALL_STOP: &[(&str, &str)] = &[("MOOS_MANUAL_OVERRIDE", "true")];

/// Errors of command handling.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CommandError {
    /// The message is not one the page sends.
    #[error("bad message: {0}")]
    BadMessage(String),
    /// Writes are disabled.
    #[error("this map is view-only")]
    ViewOnly,
    /// No such button or action.
    #[error("no {what} number {index}")]
    NoSuch {
        /// `button` or `action`.
        what: &'static str,
        /// The index asked for.
        index: usize,
    },
    /// No such vehicle.
    #[error("no vehicle named {0:?}")]
    NoVehicle(String),
    /// A poke's variable name.
    #[error("bad variable name {0:?}")]
    BadName(String),
    /// Not available here (a live command during a replay, or the other way round).
    #[error("{0} is not available in this mode")]
    Unavailable(&'static str),
    /// The bus refused a write.
    #[error("{0}")]
    Bus(String),
}

/// A named group of posts (a button or an action entry).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Command {
    /// The label shown.
    pub label: String,
    /// `(variable, value)` in order.
    pub posts: Vec<(String, String)>,
}

/// The buttons and actions of a mission.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct CommandSet {
    /// `button_one` … `button_four` that post something, in that order.
    pub buttons: Vec<Command>,
    /// The action menu.
    pub actions: Vec<Command>,
    /// The `scope` variables (the variables panel's first rows).
    pub scope: Vec<String>,
}

fn split_posts(value: &str) -> (Option<String>, Vec<(String, String)>) {
    let mut label = None;
    let mut posts = Vec::new();
    for part in value.split('#') {
        let (k, v) = match part.split_once('=') {
            Some((k, v)) => (k.trim(), v.trim()),
            None => (part.trim(), ""),
        };
        if k.is_empty() {
            continue;
        }
        if v.is_empty() {
            label = Some(k.to_string());
        } else {
            posts.push((k.to_string(), v.to_string()));
        }
    }
    (label, posts)
}

const BUTTONS: [&str; 4] = ["button_one", "button_two", "button_three", "button_four"];

impl CommandSet {
    /// Read a pMarineViewer block.
    pub fn from_block(b: &ProcessConfig) -> CommandSet {
        let mut set = CommandSet::default();
        for name in BUTTONS {
            let mut cmd = Command {
                label: String::new(),
                posts: Vec::new(),
            };
            for v in b.values(name) {
                let (label, posts) = split_posts(v);
                if let Some(l) = label {
                    cmd.label = l;
                }
                cmd.posts.extend(posts);
            }
            if !cmd.posts.is_empty() {
                if cmd.label.is_empty() {
                    cmd.label = name.to_string();
                }
                set.buttons.push(cmd);
            }
        }
        for p in &b.params {
            let key = p.key.to_ascii_lowercase();
            if key != "action" && key != "action+" {
                continue;
            }
            let (_, mut posts) = split_posts(&p.value);
            let menu_key = posts
                .iter()
                .position(|(k, _)| k.eq_ignore_ascii_case("MENU_KEY"))
                .map(|i| posts.remove(i).1);
            if posts.is_empty() {
                continue;
            }
            match &menu_key {
                Some(k) => match set.actions.iter_mut().find(|a| &a.label == k) {
                    Some(a) => a.posts.extend(posts),
                    None => set.actions.push(Command {
                        label: k.clone(),
                        posts,
                    }),
                },
                None => {
                    let label = posts
                        .iter()
                        .map(|(k, v)| format!("{k}={v}"))
                        .collect::<Vec<_>>()
                        .join(", ");
                    set.actions.push(Command { label, posts });
                }
            }
        }
        set.scope = b
            .values("scope")
            .flat_map(|v| v.split(','))
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect();
        set
    }
}

/// Which vehicles a command goes to.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize, Default)]
#[serde(untagged)]
pub enum Target {
    /// Every vehicle (`"all"` or absent).
    #[default]
    All,
    /// One vehicle by name.
    One(String),
}

/// A message from the page.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum ClientMsg {
    /// Press button `index` (of the hello's `buttons`).
    Button {
        /// Which.
        index: usize,
        /// To whom.
        #[serde(default)]
        target: Option<String>,
    },
    /// Choose action `index`.
    Action {
        /// Which.
        index: usize,
        /// To whom.
        #[serde(default)]
        target: Option<String>,
    },
    /// All-stop (always every vehicle unless a target is given).
    Allstop {
        /// To whom.
        #[serde(default)]
        target: Option<String>,
    },
    /// Post one variable, like uPokeDB.
    Poke {
        /// Variable.
        var: String,
        /// Value (a number is posted as a double).
        value: String,
        /// To whom.
        #[serde(default)]
        target: Option<String>,
    },
    /// The variables shown in the variables panel.
    Watch {
        /// Their names.
        vars: Vec<String>,
    },
    /// Replay: play.
    Play,
    /// Replay: pause.
    Pause,
    /// Replay: playback speed (log seconds per second).
    Speed {
        /// The factor.
        x: f64,
    },
    /// Replay: jump to a time (MOOS seconds).
    Seek {
        /// The time.
        time: f64,
    },
    /// Replay: the samples of a numeric variable, for the plot.
    Series {
        /// Request id, echoed.
        id: u64,
        /// Variable.
        var: String,
        /// Vehicle (default: the first that has it).
        #[serde(default)]
        veh: Option<String>,
    },
}

impl ClientMsg {
    /// Parse one message.
    pub fn parse(text: &str) -> Result<ClientMsg, CommandError> {
        serde_json::from_str(text).map_err(|e| CommandError::BadMessage(e.to_string()))
    }
}

/// Whether `name` can be a MOOS variable name written from the page.
pub fn valid_var_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 128
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'.' || b == b'-')
}

/// A value as pMarineViewer posts it: a number is a double, anything else a string.
pub fn post_value(v: &str) -> crate::bus::Value {
    match v.trim().parse::<f64>() {
        Ok(d) if d.is_finite() => crate::bus::Value::Double(d),
        _ => crate::bus::Value::String(v.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn block(text: &str) -> ProcessConfig {
        let m = backseat_helm::mission::parse_moos(text, "t.moos").unwrap();
        m.block("pMarineViewer").unwrap().clone()
    }

    #[test]
    fn s1_alpha_buttons_and_actions() {
        let b = block(
            "ProcessConfig = pMarineViewer\n{\n  scope = SUMMARY\n  scope = RETURN,WPT_STAT\n\
             button_one = DEPLOY # DEPLOY=true\n\
             button_one = MOOS_MANUAL_OVERRIDE=false # RETURN=false\n\
             button_two = RETURN # RETURN=true\n\
             button_three = SLOWER # WPT_UPDATE=speed=1.5\n\
             button_four = FASTER # WPT_UPDATE=speed=3.5\n\
             action  = MENU_KEY=deploy # DEPLOY = true # RETURN = false\n\
             action+ = MENU_KEY=deploy # MOOS_MANUAL_OVERRIDE=false\n\
             action  = RETURN=true\n\
             action  = UPDATES_RETURN=speed=1.4\n}\n",
        );
        let s = CommandSet::from_block(&b);
        let labels: Vec<&str> = s.buttons.iter().map(|b| b.label.as_str()).collect();
        assert_eq!(labels, ["DEPLOY", "RETURN", "SLOWER", "FASTER"]);
        let p = |v: &[(&str, &str)]| -> Vec<(String, String)> {
            v.iter()
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect()
        };
        assert_eq!(
            s.buttons[0].posts,
            p(&[
                ("DEPLOY", "true"),
                ("MOOS_MANUAL_OVERRIDE", "false"),
                ("RETURN", "false")
            ])
        );
        assert_eq!(s.buttons[2].posts, p(&[("WPT_UPDATE", "speed=1.5")]));
        assert_eq!(s.actions.len(), 3);
        assert_eq!(s.actions[0].label, "deploy");
        assert_eq!(
            s.actions[0].posts,
            p(&[
                ("DEPLOY", "true"),
                ("RETURN", "false"),
                ("MOOS_MANUAL_OVERRIDE", "false")
            ])
        );
        assert_eq!(s.actions[2].posts, p(&[("UPDATES_RETURN", "speed=1.4")]));
        assert_eq!(s.scope, ["SUMMARY", "RETURN", "WPT_STAT"]);
    }

    #[test]
    fn messages_parse() {
        assert_eq!(
            ClientMsg::parse(r#"{"type":"button","index":0}"#).unwrap(),
            ClientMsg::Button {
                index: 0,
                target: None
            }
        );
        assert_eq!(
            ClientMsg::parse(r#"{"type":"poke","var":"X","value":"2","target":"abe"}"#).unwrap(),
            ClientMsg::Poke {
                var: "X".into(),
                value: "2".into(),
                target: Some("abe".into())
            }
        );
        assert_eq!(
            ClientMsg::parse(r#"{"type":"seek","time":12.5}"#).unwrap(),
            ClientMsg::Seek { time: 12.5 }
        );
        for bad in [
            "",
            "{}",
            "[1]",
            r#"{"type":"button"}"#,
            r#"{"type":"button","index":-1}"#,
            r#"{"type":"launch"}"#,
            r#"{"type":"poke","var":"X","value":"1","extra":1}"#,
        ] {
            assert!(ClientMsg::parse(bad).is_err(), "{bad}");
        }
        assert!(valid_var_name("WPT_UPDATE"));
        assert!(!valid_var_name("A B"));
        assert!(!valid_var_name(""));
        assert_eq!(post_value("3.5"), crate::bus::Value::Double(3.5));
        assert_eq!(
            post_value("speed=1.5"),
            crate::bus::Value::String("speed=1.5".into())
        );
    }

    proptest! {
        /// Any text from a page is a message or an error, never a panic.
        #[test]
        fn garbage_never_panics(s in "\\PC{0,120}") {
            let _ = ClientMsg::parse(&s);
            let _ = split_posts(&s);
        }

        /// JSON-shaped garbage too.
        #[test]
        fn json_near_misses_never_panic(t in "(button|action|allstop|poke|watch|play|pause|speed|seek|series|x)",
                                        k in "(index|var|value|target|vars|x|time|id|veh)",
                                        v in "(0|-1|1e400|\"a\"|null|\\[\\]|\\{\\}|true)") {
            let _ = ClientMsg::parse(&format!("{{\"type\":\"{t}\",\"{k}\":{v}}}"));
        }
    }
}
