//! The digital twin: the closed-loop plant behind the real protocols on loopback.

pub mod board_server;
pub mod fault;
pub mod netft_server;
