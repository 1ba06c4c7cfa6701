//! The digital twin: the closed-loop plant behind the real protocols on loopback.

pub mod netft_server;
pub mod fault;
