//! The `[moos] connect` bridge (spec §12.5, §12.7): instead of serving the
//! bus, backseat becomes a client of an existing MOOSDB and mirrors variables
//! both ways.
//!
//! * Local → remote: every local write matching a `publish` pattern (except
//!   the local DB's own `DB_*` variables) is posted with `src` = our client
//!   name and the local `src_aux`.
//! * Remote → local: a wildcard registration per `subscribe` pattern; every
//!   notification not written by us is published on the local bus under its
//!   remote writer's name (so local tasks see e.g. `pMarineViewer`).
//!
//! Loops are avoided on both sides: the local bus does not echo the bridge's
//! own writes back to it (`echo: false`), and the remote echoes of our posts
//! carry our name and are dropped. The bridge reconnects with a fixed delay
//! and sends the asynchronous timing message every second.

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use backseat_protocols::moos::{MsgType, WildcardSpec};
use tracing::{debug, info, warn};

use super::client::{self, ClientError};
use super::{message_to_var, var_to_message};
use crate::bus::{Bus, ClientOptions, Overflow, Var};

/// Bridge settings.
#[derive(Debug, Clone)]
pub struct BridgeConfig {
    /// The MOOSDB, `host:port`.
    pub addr: String,
    /// Our client name there.
    pub name: String,
    /// Remote variable patterns to mirror locally.
    pub subscribe: Vec<String>,
    /// Local variable patterns to post remotely.
    pub publish: Vec<String>,
    /// Bound of the local queue feeding the remote.
    pub queue_capacity: usize,
    /// Delay before reconnecting.
    pub reconnect_delay: Duration,
}

/// Run the bridge until `shutdown` resolves.
pub async fn run(bus: Bus, cfg: BridgeConfig, shutdown: impl Future<Output = ()>) {
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            _ = &mut shutdown => return,
            r = session(&bus, &cfg) => match r {
                Ok(()) => return,
                Err(e) => warn!(addr = %cfg.addr, error = %e, "MOOS bridge disconnected"),
            },
        }
        tokio::select! {
            _ = &mut shutdown => return,
            _ = tokio::time::sleep(cfg.reconnect_delay) => {}
        }
    }
}

async fn session(bus: &Bus, cfg: &BridgeConfig) -> Result<(), ClientError> {
    let (mut tx, mut rx, welcome) = client::connect(
        cfg.addr.as_str(),
        &cfg.name,
        bus.now().as_secs_f64(),
        Duration::from_secs(5),
    )
    .await?;
    info!(addr = %cfg.addr, community = %welcome.community, skew = welcome.skew, "MOOS bridge connected");
    let local = Arc::new(
        bus.connect(
            &format!("{}@bridge", cfg.name),
            ClientOptions {
                queue_capacity: cfg.queue_capacity,
                overflow: Overflow::DropNewest,
                echo: false,
            },
        )
        .map_err(|e| ClientError::Io(std::io::Error::other(e.to_string())))?,
    );
    for p in &cfg.publish {
        local.subscribe_pattern("*", p, Duration::ZERO);
    }
    let mut regs: Vec<_> = cfg
        .subscribe
        .iter()
        .map(|p| {
            client::wildcard_register(&WildcardSpec {
                app_pattern: "*".into(),
                var_pattern: p.clone(),
                interval: 0.0,
            })
        })
        .collect();
    tx.send(&mut regs).await?;
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    let mut batch: Vec<Arc<Var>> = Vec::new();
    let db = bus.db_name().to_owned();
    loop {
        tokio::select! {
            _ = tick.tick() => tx.send_timing(bus.now().as_secs_f64()).await?,
            n = local.recv_many(&mut batch, 4096) => {
                if n == 0 {
                    return Ok(());
                }
                let mut out: Vec<_> = batch
                    .drain(..)
                    .filter(|v| v.source != db)
                    .map(|v| {
                        let mut m = var_to_message(&v, bus.community());
                        m.source.clone_from(&cfg.name);
                        m
                    })
                    .collect();
                if !out.is_empty() {
                    tx.send(&mut out).await?;
                }
            }
            msgs = rx.recv() => {
                let vars = msgs?
                    .into_iter()
                    .filter(|m| m.kind == MsgType::Notify && m.source != cfg.name)
                    .filter_map(message_to_var);
                for e in local.publish_many(vars) {
                    debug!(error = %e, "remote write rejected locally");
                }
            }
        }
    }
}
