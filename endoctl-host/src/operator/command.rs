//! The operator's commands and their text form (one per line on the terminal).

use core::fmt;
use core::str::FromStr;

use endoctl::workflow::Event;

/// One operator command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Command {
    /// The PTM strings are buckled on and delivering (`ptm`).
    PtmConnected,
    /// Register the pose at the canal entrance (`register`).
    Register,
    /// Start the automated procedure (`start`).
    Start,
    /// Stop: always accepted, the controller halts (`stop`).
    Stop,
    /// Withdraw the file for irrigation (`flush`).
    Flush,
    /// The file was changed; with `resume`, the next insertion resumes at the deepest depth
    /// reached (`exchange` / `exchange-new`).
    FileExchange {
        /// Resume at the previous maximum depth.
        resume: bool,
    },
    /// Acknowledge a halt or troubleshooting (`reset`); also brings a lost robot link back.
    Reset,
}

impl Command {
    /// The workflow event this command sends.
    ///
    /// ```
    /// use endoctl_host::operator::Command;
    /// assert_eq!(Command::Stop.event(), endoctl::workflow::Event::Stop);
    /// ```
    pub fn event(self) -> Event {
        match self {
            Self::PtmConnected => Event::PtmConnected,
            Self::Register => Event::Register,
            Self::Start => Event::Start,
            Self::Stop => Event::Stop,
            Self::Flush => Event::FlushRequest,
            Self::FileExchange { resume } => Event::FileExchange { resume },
            Self::Reset => Event::Reset,
        }
    }

    /// The text form (what [`FromStr`] reads).
    pub fn name(self) -> &'static str {
        match self {
            Self::PtmConnected => "ptm",
            Self::Register => "register",
            Self::Start => "start",
            Self::Stop => "stop",
            Self::Flush => "flush",
            Self::FileExchange { resume: true } => "exchange",
            Self::FileExchange { resume: false } => "exchange-new",
            Self::Reset => "reset",
        }
    }

    /// Every command, for help texts and tests.
    pub const ALL: [Command; 8] = [
        Self::PtmConnected,
        Self::Register,
        Self::Start,
        Self::Stop,
        Self::Flush,
        Self::FileExchange { resume: true },
        Self::FileExchange { resume: false },
        Self::Reset,
    ];
}

impl fmt::Display for Command {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A line that is not a command.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    /// The text read (trimmed, at most 40 characters).
    pub text: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "unknown command {:?}; one of:", self.text)?;
        for c in Command::ALL {
            write!(f, " {c}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ParseError {}

impl FromStr for Command {
    type Err = ParseError;

    /// ```
    /// use endoctl_host::operator::Command;
    /// assert_eq!(" Start ".parse(), Ok(Command::Start));
    /// assert!("go".parse::<Command>().is_err());
    /// ```
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim().to_ascii_lowercase();
        Command::ALL
            .into_iter()
            .find(|c| c.name() == t)
            .ok_or_else(|| ParseError {
                text: t.chars().take(40).collect(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_command_reads_back_from_its_name() {
        for c in Command::ALL {
            assert_eq!(c.name().parse::<Command>(), Ok(c));
            assert_eq!(c.to_string().to_uppercase().parse::<Command>(), Ok(c));
        }
    }

    #[test]
    fn the_events_are_the_workflows() {
        assert_eq!(Command::Flush.event(), Event::FlushRequest);
        assert_eq!(
            Command::FileExchange { resume: false }.event(),
            Event::FileExchange { resume: false }
        );
        assert_eq!(Command::Reset.event(), Event::Reset);
    }

    #[test]
    fn an_unknown_line_lists_the_commands() {
        let e = "halt now".parse::<Command>().unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("\"halt now\""), "{msg}");
        assert!(msg.contains("reset"), "{msg}");
    }
}
