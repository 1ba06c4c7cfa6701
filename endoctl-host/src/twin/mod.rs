//! The digital twin: the closed-loop plant behind the real protocols on loopback, and the very
//! same station (loop, glue, configuration) running against it ([`run()`]).

pub mod answer;
pub mod board_server;
pub mod fault;
pub mod netft_server;
pub mod run;
pub mod summary;
pub mod world;

pub use run::{TwinError, TwinOptions, run};
pub use summary::TwinSummary;
