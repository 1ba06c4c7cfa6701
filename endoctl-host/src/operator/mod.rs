//! The operator's side: the dentist's commands of the paper's GUI (connect PTM, register,
//! start, stop, flush, file exchange, reset), parsed from text ([`Command`]) and carried to the
//! control thread by one [`CommandChannel`] that the terminal, the twin's scripted dentist and
//! (next) the monitor page all use.

mod channel;
mod command;

pub use channel::{CAPACITY, CommandChannel, CommandSender, SendError};
pub use command::{Command, ParseError};
