//! SIGTERM and SIGINT as the daemon's shutdown signal: systemd stops a service with
//! SIGTERM, an operator at a terminal with Ctrl-C. Either resolves [`shutdown`]; if the
//! handlers cannot be installed it never resolves (the process is then only killable).

/// Resolves on the first SIGTERM or SIGINT.
pub async fn shutdown() {
    use tokio::signal::unix::{signal, SignalKind};
    let term = signal(SignalKind::terminate());
    let int = signal(SignalKind::interrupt());
    match (term, int) {
        (Ok(mut t), Ok(mut i)) => {
            tokio::select! {
                _ = t.recv() => tracing::info!("SIGTERM"),
                _ = i.recv() => tracing::info!("SIGINT"),
            }
        }
        (Ok(mut t), Err(_)) => {
            t.recv().await;
        }
        (Err(_), Ok(mut i)) => {
            i.recv().await;
        }
        (Err(_), Err(_)) => std::future::pending::<()>().await,
    }
}
