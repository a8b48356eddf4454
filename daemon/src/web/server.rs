//! The HTTP server of the map (axum): the embedded page, the background image, a stats
//! endpoint, and `/ws`, the WebSocket each page keeps open.
//!
//! On `/ws` the server first sends a `hello` (mode, vehicles, buttons, actions, the
//! all-stop's posts, view-only, the background), then a `frame` of the scene's changes
//! every `1/frame_hz` s when anything changed ([`super::scene::Frame`]), and answers each
//! message of the page ([`ClientMsg`]) with an `ack` (or a `series` for the plot). A frame
//! is sent under a `send_timeout`: a browser that does not take it in time is dropped
//! and counted (`/api/stats`: `dropped_slow`), and it never held anything but its own
//! task.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use serde::Serialize;
use tokio::sync::watch;

use super::assets::{self, Image};
use super::commands::{valid_var_name, ClientMsg, CommandError, CommandSet, ALL_STOP};
use super::feed::LiveHub;
use super::replay::{Replay, Session};
use super::scene::{ReplayState, Watch, STATUS_VARS};

/// Where the map's data comes from.
#[derive(Debug, Clone)]
pub enum Source {
    /// A running daemon or sim.
    Live(Arc<LiveHub>),
    /// Logs (`backseat view`).
    Replay(Arc<Replay>),
}

/// Counters of the server (`/api/stats`).
#[derive(Debug, Default)]
pub struct Stats {
    /// Pages connected so far.
    pub connections: AtomicU64,
    /// Pages connected now.
    pub open: AtomicU64,
    /// Frames sent.
    pub frames: AtomicU64,
    /// Frame bytes sent.
    pub bytes: AtomicU64,
    /// Pages dropped for not taking a frame within `send_timeout`.
    pub dropped_slow: AtomicU64,
    /// Commands carried out.
    pub commands: AtomicU64,
    /// Commands refused.
    pub refused: AtomicU64,
}

/// What the server serves.
#[derive(Debug)]
pub struct AppState {
    /// The data.
    pub source: Source,
    /// Buttons and actions.
    pub commands: CommandSet,
    /// No writes from the page.
    pub view_only: bool,
    /// Frames per second.
    pub frame_hz: f64,
    /// Drop a page that takes no frame for this long.
    pub send_timeout: Duration,
    /// The background.
    pub image: Option<Image>,
    /// The page title (mission name).
    pub title: String,
    /// Counters.
    pub stats: Stats,
    /// Becomes true at shutdown.
    pub stop: watch::Receiver<bool>,
}

#[derive(Serialize)]
struct Hello<'a> {
    #[serde(rename = "type")]
    ty: &'static str,
    mode: &'static str,
    title: &'a str,
    view_only: bool,
    vehicles: Vec<String>,
    buttons: &'a [super::commands::Command],
    actions: &'a [super::commands::Command],
    allstop: &'static [(&'static str, &'static str)],
    scope: &'a [String],
    status_vars: &'static [&'static str],
    image: Option<&'a assets::Background>,
    frame_hz: f64,
    range: Option<(f64, f64)>,
}

fn hello(st: &AppState) -> String {
    let (mode, vehicles, range) = match &st.source {
        Source::Live(h) => ("live", h.vehicles(), None),
        Source::Replay(r) => ("replay", r.vehicles().to_vec(), Some(r.range())),
    };
    let h = Hello {
        ty: "hello",
        mode,
        title: &st.title,
        view_only: st.view_only || matches!(st.source, Source::Replay(_)),
        vehicles,
        buttons: &st.commands.buttons,
        actions: &st.commands.actions,
        allstop: ALL_STOP,
        scope: &st.commands.scope,
        status_vars: STATUS_VARS,
        image: st.image.as_ref().map(|i| &i.placed),
        frame_hz: st.frame_hz,
        range,
    };
    serde_json::to_string(&h).unwrap_or_default()
}

/// The router.
pub fn router(state: Arc<AppState>) -> Router {
    Router::new()
        .route("/", get(index))
        .route("/index.html", get(index))
        .route("/app.js", get(app_js))
        .route("/style.css", get(style_css))
        .route("/image", get(image))
        .route("/api/hello", get(api_hello))
        .route("/api/stats", get(api_stats))
        .route("/ws", get(ws))
        .with_state(state)
}

async fn index() -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        assets::INDEX_HTML,
    )
        .into_response()
}

async fn app_js() -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/javascript; charset=utf-8"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        assets::APP_JS,
    )
        .into_response()
}

async fn style_css() -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/css; charset=utf-8"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        assets::STYLE_CSS,
    )
        .into_response()
}

async fn image(State(st): State<Arc<AppState>>) -> Response {
    match &st.image {
        Some(i) => ([(header::CONTENT_TYPE, i.mime)], i.bytes.clone()).into_response(),
        None => (axum::http::StatusCode::NOT_FOUND, "no background image").into_response(),
    }
}

async fn api_hello(State(st): State<Arc<AppState>>) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], hello(&st)).into_response()
}

async fn api_stats(State(st): State<Arc<AppState>>) -> Response {
    let s = &st.stats;
    let l = |a: &AtomicU64| a.load(Ordering::Relaxed);
    let (bus_drops, rejected) = match &st.source {
        Source::Live(h) => (h.bus_drops(), h.scene().rejected),
        Source::Replay(_) => (0, 0),
    };
    let body = serde_json::json!({
        "connections": l(&s.connections),
        "open": l(&s.open),
        "frames": l(&s.frames),
        "bytes": l(&s.bytes),
        "dropped_slow": l(&s.dropped_slow),
        "commands": l(&s.commands),
        "refused": l(&s.refused),
        "bus_drops": bus_drops,
        "rejected_posts": rejected,
    });
    (
        [(header::CONTENT_TYPE, "application/json")],
        body.to_string(),
    )
        .into_response()
}

async fn ws(State(st): State<Arc<AppState>>, up: WebSocketUpgrade) -> Response {
    up.on_upgrade(move |socket| session(socket, st))
}

/// Send under the timeout; false when the page is gone or too slow.
async fn send(socket: &mut WebSocket, st: &AppState, text: String) -> bool {
    let n = text.len() as u64;
    match tokio::time::timeout(st.send_timeout, socket.send(Message::Text(text.into()))).await {
        Ok(Ok(())) => {
            st.stats.bytes.fetch_add(n, Ordering::Relaxed);
            true
        }
        Ok(Err(_)) => false,
        Err(_) => {
            st.stats.dropped_slow.fetch_add(1, Ordering::Relaxed);
            tracing::info!(
                "web map: a browser took no frame for {:?}; dropped",
                st.send_timeout
            );
            false
        }
    }
}

fn ack(ok: bool, what: &str, msg: &str) -> String {
    serde_json::json!({"type": "ack", "ok": ok, "what": what, "msg": msg}).to_string()
}

/// What a message did.
enum Reply {
    Text(String),
    None,
}

fn handle(st: &AppState, text: &str, watch: &mut Watch, replay: Option<&mut Session>) -> Reply {
    let msg = match ClientMsg::parse(text) {
        Ok(m) => m,
        Err(e) => return Reply::Text(ack(false, "message", &e.to_string())),
    };
    let live = match &st.source {
        Source::Live(h) => Some(h),
        Source::Replay(_) => None,
    };
    let post = |what: String, target: Option<&str>, posts: &[(String, String)]| {
        let r = (|| {
            if st.view_only {
                return Err(CommandError::ViewOnly);
            }
            let hub = live.ok_or(CommandError::Unavailable("posting"))?;
            hub.post(target, posts)
        })();
        match r {
            Ok(vehicles) => {
                st.stats.commands.fetch_add(1, Ordering::Relaxed);
                let text = posts
                    .iter()
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(", ");
                tracing::info!(command = %what, posts = %text, to = %vehicles.join(","), "web map command");
                Reply::Text(ack(
                    true,
                    &what,
                    &format!("{text} → {}", vehicles.join(", ")),
                ))
            }
            Err(e) => {
                st.stats.refused.fetch_add(1, Ordering::Relaxed);
                Reply::Text(ack(false, &what, &e.to_string()))
            }
        }
    };
    match msg {
        ClientMsg::Button { index, target } => match st.commands.buttons.get(index) {
            Some(b) => post(format!("button {}", b.label), target.as_deref(), &b.posts),
            None => Reply::Text(ack(
                false,
                "button",
                &CommandError::NoSuch {
                    what: "button",
                    index,
                }
                .to_string(),
            )),
        },
        ClientMsg::Action { index, target } => match st.commands.actions.get(index) {
            Some(a) => post(format!("action {}", a.label), target.as_deref(), &a.posts),
            None => Reply::Text(ack(
                false,
                "action",
                &CommandError::NoSuch {
                    what: "action",
                    index,
                }
                .to_string(),
            )),
        },
        ClientMsg::Allstop { target } => {
            let posts: Vec<(String, String)> = ALL_STOP
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect();
            post("ALL STOP".into(), target.as_deref(), &posts)
        }
        ClientMsg::Poke { var, value, target } => {
            if !valid_var_name(&var) {
                return Reply::Text(ack(false, "poke", &CommandError::BadName(var).to_string()));
            }
            post(format!("poke {var}"), target.as_deref(), &[(var, value)])
        }
        ClientMsg::Watch { vars } => {
            watch.vars = vars.into_iter().take(256).collect();
            Reply::None
        }
        ClientMsg::Play | ClientMsg::Pause | ClientMsg::Speed { .. } | ClientMsg::Seek { .. } => {
            let Some(s) = replay else {
                return Reply::Text(ack(
                    false,
                    "replay",
                    &CommandError::Unavailable("replay control").to_string(),
                ));
            };
            match msg {
                ClientMsg::Play => {
                    if s.head() >= s.replay().range().1 {
                        let start = s.replay().range().0;
                        s.seek(start);
                    }
                    s.playing = true;
                }
                ClientMsg::Pause => s.playing = false,
                ClientMsg::Speed { x } if x.is_finite() && x > 0.0 => s.speed = x.min(1000.0),
                ClientMsg::Seek { time } => s.seek(time),
                _ => {}
            }
            Reply::None
        }
        ClientMsg::Series { id, var, veh } => {
            let Source::Replay(r) = &st.source else {
                return Reply::Text(ack(
                    false,
                    "series",
                    &CommandError::Unavailable("series").to_string(),
                ));
            };
            let (veh, pts) = r.series(&var, veh.as_deref(), 4000);
            Reply::Text(
                serde_json::json!({"type": "series", "id": id, "var": var, "veh": veh, "points": pts})
                    .to_string(),
            )
        }
    }
}

async fn session(mut socket: WebSocket, st: Arc<AppState>) {
    st.stats.connections.fetch_add(1, Ordering::Relaxed);
    st.stats.open.fetch_add(1, Ordering::Relaxed);
    run_session(&mut socket, &st).await;
    st.stats.open.fetch_sub(1, Ordering::Relaxed);
}

async fn run_session(socket: &mut WebSocket, st: &AppState) {
    if !send(socket, st, hello(st)).await {
        return;
    }
    let mut watch = Watch {
        vars: st.commands.scope.iter().cloned().collect(),
    };
    let mut replay = match &st.source {
        Source::Replay(r) => Some(Session::new(r.clone())),
        Source::Live(_) => None,
    };
    let mut since = 0u64;
    let mut last_shown: Option<(bool, f64, f64)> = None;
    let mut last_tick = Instant::now();
    let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / st.frame_hz));
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut stop = st.stop.clone();
    loop {
        tokio::select! {
            m = socket.recv() => {
                let text = match m {
                    Some(Ok(Message::Text(t))) => t,
                    Some(Ok(Message::Close(_))) | None | Some(Err(_)) => return,
                    Some(Ok(_)) => continue,
                };
                let before = watch.vars.clone();
                match handle(st, text.as_str(), &mut watch, replay.as_mut()) {
                    Reply::Text(t) => {
                        if !send(socket, st, t).await {
                            return;
                        }
                    }
                    Reply::None => {}
                }
                if watch.vars != before {
                    // Newly watched variables come with their current values.
                    since = 0;
                }
            }
            _ = ticker.tick() => {
                let now = Instant::now();
                let dt = now.duration_since(last_tick).as_secs_f64();
                last_tick = now;
                let text = match (&st.source, replay.as_mut()) {
                    (Source::Live(hub), _) => {
                        let mut sc = hub.scene();
                        if since != 0 && sc.seq() == since {
                            continue;
                        }
                        let f = sc.frame(since, &watch);
                        since = f.seq;
                        serde_json::to_string(&f).unwrap_or_default()
                    }
                    (Source::Replay(_), Some(s)) => {
                        s.advance(dt);
                        if s.reset {
                            s.reset = false;
                            since = 0;
                        }
                        let state = ReplayState {
                            playing: s.playing,
                            speed: s.speed,
                            start: s.replay().range().0,
                            end: s.replay().range().1,
                        };
                        let head = s.head();
                        let shown = (state.playing, state.speed, head);
                        let sc = s.scene();
                        let mut f = sc.frame(since, &watch);
                        if since != 0 && f.is_empty() && last_shown == Some(shown) {
                            continue;
                        }
                        last_shown = Some(shown);
                        f.time = head;
                        f.replay = Some(state);
                        since = f.seq;
                        serde_json::to_string(&f).unwrap_or_default()
                    }
                    (Source::Replay(_), None) => return,
                };
                st.stats.frames.fetch_add(1, Ordering::Relaxed);
                if !send(socket, st, text).await {
                    return;
                }
            }
            _ = async { let _ = stop.wait_for(|s| *s).await; } => {
                let _ = tokio::time::timeout(Duration::from_millis(200), socket.send(Message::Close(None))).await;
                return;
            }
        }
    }
}

/// Serve `state` on `listener` until `state.stop` turns true.
pub async fn serve(listener: tokio::net::TcpListener, state: Arc<AppState>) -> std::io::Result<()> {
    let mut stop = state.stop.clone();
    axum::serve(
        listener,
        router(state).into_make_service_with_connect_info::<SocketAddr>(),
    )
    .with_graceful_shutdown(async move {
        let _ = stop.wait_for(|s| *s).await;
    })
    .await
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::{Bus, BusConfig};
    use crate::clock::{Clock, Timestamp};
    use crate::web::commands::Command;

    fn state(view_only: bool) -> (Arc<AppState>, Bus, watch::Sender<bool>) {
        let (clock, _m) = Clock::mock(Timestamp::from_secs_f64(10.0));
        let bus = Bus::new(clock, BusConfig::default());
        let (tx, stop) = watch::channel(false);
        let (hub, _tasks) =
            LiveHub::start(vec![("abe".into(), bus.clone())], None, stop.clone()).unwrap();
        let st = Arc::new(AppState {
            source: Source::Live(hub),
            commands: CommandSet {
                buttons: vec![Command {
                    label: "DEPLOY".into(),
                    posts: vec![("DEPLOY".into(), "true".into())],
                }],
                actions: Vec::new(),
                scope: vec!["NAV_X".into()],
            },
            view_only,
            frame_hz: 10.0,
            send_timeout: Duration::from_secs(1),
            image: None,
            title: "t".into(),
            stats: Stats::default(),
            stop,
        });
        (st, bus, tx)
    }

    fn reply(st: &AppState, msg: &str) -> serde_json::Value {
        let mut w = Watch::default();
        match handle(st, msg, &mut w, None) {
            Reply::Text(t) => serde_json::from_str(&t).unwrap(),
            Reply::None => serde_json::Value::Null,
        }
    }

    #[tokio::test]
    async fn commands_post_and_view_only_refuses() {
        let (st, bus, _tx) = state(false);
        let h: serde_json::Value = serde_json::from_str(&hello(&st)).unwrap();
        assert_eq!(h["buttons"][0]["label"], "DEPLOY");
        assert_eq!(h["allstop"][0][0], "MOOS_MANUAL_OVERRIDE");
        assert_eq!(h["view_only"], false);
        let r = reply(&st, r#"{"type":"button","index":0}"#);
        assert_eq!(r["ok"], true, "{r}");
        assert_eq!(bus.get("DEPLOY").unwrap().value.to_string(), "true");
        let r = reply(&st, r#"{"type":"allstop"}"#);
        assert_eq!(r["ok"], true, "{r}");
        assert_eq!(
            bus.get("MOOS_MANUAL_OVERRIDE").unwrap().value.to_string(),
            "true"
        );
        assert_eq!(reply(&st, r#"{"type":"button","index":7}"#)["ok"], false);
        assert_eq!(
            reply(&st, r#"{"type":"poke","var":"A B","value":"1"}"#)["ok"],
            false
        );
        assert_eq!(reply(&st, r#"{"type":"seek","time":1}"#)["ok"], false);
        assert_eq!(reply(&st, "nonsense")["ok"], false);
        assert_eq!(st.stats.commands.load(Ordering::Relaxed), 2);

        let (ro, bus, _tx) = state(true);
        for m in [
            r#"{"type":"button","index":0}"#,
            r#"{"type":"allstop"}"#,
            r#"{"type":"poke","var":"X","value":"1"}"#,
        ] {
            let r = reply(&ro, m);
            assert_eq!(r["ok"], false, "{m}: {r}");
            assert!(r["msg"].as_str().unwrap().contains("view-only"), "{r}");
        }
        assert!(bus.get("DEPLOY").is_none() && bus.get("X").is_none());
        let h: serde_json::Value = serde_json::from_str(&hello(&ro)).unwrap();
        assert_eq!(h["view_only"], true);
    }
}
