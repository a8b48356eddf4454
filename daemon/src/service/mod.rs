//! The daemon as a service (platforms spec §6; STYLE §3): [`daemon`] runs it, [`notify`]
//! speaks systemd's notification protocol, [`supervisor`] restarts failed drivers,
//! [`signals`] turns SIGTERM/SIGINT into the shutdown signal, and [`shore_status`] gives a
//! shoreside its status line.

pub mod daemon;
pub mod notify;
pub mod shore_status;
pub mod signals;
pub mod supervisor;
