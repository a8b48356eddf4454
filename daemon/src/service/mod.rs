//! The daemon as a service (platforms spec §6; STYLE §3): [`daemon`] runs it, [`notify`]
//! speaks systemd's notification protocol, [`supervisor`] restarts failed drivers, and
//! [`signals`] turns SIGTERM/SIGINT into the shutdown signal.

pub mod daemon;
pub mod notify;
pub mod signals;
pub mod supervisor;
