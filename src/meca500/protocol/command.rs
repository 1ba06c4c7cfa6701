//! Client → robot commands: `Name` or `Name(arg1,arg2,...)`, NUL terminated (docs/meca500.md,
//! "Framing").

use heapless::{String, Vec};

use super::text::{Writer, field_count, fields, parse_flag, parse_float, parse_floats, parse_uint};
use super::{EncodeError, ParseError};

/// Capacity of [`Command::Other`]'s name, bytes.
pub const MAX_NAME: usize = 32;
/// Capacity of [`Command::Other`]'s argument list, bytes.
pub const MAX_ARGS: usize = 160;
/// Capacity of a list of monitoring codes ([`Command::SetRealTimeMonitoring`],
/// [`Payload::Codes`](super::Payload::Codes)).
pub const MAX_CODES: usize = 16;

/// A command from the client to the robot.
///
/// Angles are degrees, lengths mm, times s unless stated. Parsing is case-insensitive and
/// canonicalizes; encoding writes Mecademic's spelling with arguments joined by `,` without
/// spaces (as mecademicpy does).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Command {
    /// `ActivateRobot`: power the motors (replies 2000, or 2001 if already active).
    ActivateRobot,
    /// `DeactivateRobot`: power the motors off (2004).
    DeactivateRobot,
    /// `Home`: home the joints (2002, 2003 already homed, 1014 failed).
    Home,
    /// `ResetError`: clear the error state (2005, 2006 nothing to reset).
    ResetError,
    /// `PauseMotion` (2042).
    PauseMotion,
    /// `ResumeMotion` (2043).
    ResumeMotion,
    /// `ClearMotion`: empty the motion queue (2044).
    ClearMotion,
    /// `GetStatusRobot` (2007).
    GetStatusRobot,
    /// `GetJoints` (2026).
    GetJoints,
    /// `GetPose` (2027).
    GetPose,
    /// `GetRtJointPos`: measured joints (2210).
    GetRtJointPos,
    /// `GetRtCartPos`: measured pose (2211).
    GetRtCartPos,
    /// `GetRtTargetJointPos`: target joints (2200).
    GetRtTargetJointPos,
    /// `GetRtTargetCartPos`: target pose (2201).
    GetRtTargetCartPos,
    /// `GetRobotSerial` (2083).
    GetRobotSerial,
    /// `GetFwVersionFull` (2082).
    GetFwVersionFull,
    /// `GetRealTimeMonitoring`: the enabled optional feed codes (2117).
    GetRealTimeMonitoring,
    /// `GetMonitoringInterval` (2116).
    GetMonitoringInterval,
    /// `GetCmdPendingCount` (2080).
    GetCmdPendingCount,
    /// `SyncCmdQueue(id)`: the robot answers `[2097][id]` in order with the other replies.
    SyncCmdQueue(u32),
    /// `SetCheckpoint(id)`: the robot sends `[3030][id]` when the motion queue reaches it.
    SetCheckpoint(u32),
    /// `SetVelTimeout(t)`: velocity-mode timeout, s (robot range 0.001–1, default 0.050).
    SetVelTimeout(f64),
    /// `SetMonitoringInterval(t)`: feed period, s (robot range 0.001–1).
    SetMonitoringInterval(f64),
    /// `SetCtrlPortMonitoring(0|1)`: stream the feed on the control port (firmware ≥ 9.0).
    SetCtrlPortMonitoring(bool),
    /// `SetRealTimeMonitoring(c1,c2,...)`: optional feed codes to stream, e.g. 2210, 2211.
    SetRealTimeMonitoring(Vec<u16, MAX_CODES>),
    /// `SetRtc(t)`: robot clock, seconds since the Unix epoch.
    SetRtc(u64),
    /// `MoveJointsVel(ω1,...,ω6)`: joint velocities, °/s (queued, no reply).
    MoveJointsVel([f64; 6]),
    /// `MoveLinVelTrf(vx,vy,vz,ωx,ωy,ωz)`: flange twist in the tool frame, mm/s and °/s.
    MoveLinVelTrf([f64; 6]),
    /// `MoveLinVelWrf(vx,vy,vz,ωx,ωy,ωz)`: flange twist in the world frame, mm/s and °/s.
    MoveLinVelWrf([f64; 6]),
    /// Any other well-formed command, kept verbatim: `name` is an identifier (ASCII letters,
    /// digits, `_`, starting with a letter), `args` the trimmed text between the parentheses
    /// (empty for `Name` and `Name()`). A name that is a known command parses back as that
    /// command.
    Other {
        /// The command name as received.
        name: String<MAX_NAME>,
        /// The argument list, without the parentheses.
        args: String<MAX_ARGS>,
    },
}

impl Command {
    /// Mecademic's spelling of the command name.
    ///
    /// ```
    /// use endoctl::meca500::protocol::Command;
    /// assert_eq!(Command::GetRtJointPos.name(), "GetRtJointPos");
    /// ```
    pub fn name(&self) -> &str {
        match self {
            Self::ActivateRobot => "ActivateRobot",
            Self::DeactivateRobot => "DeactivateRobot",
            Self::Home => "Home",
            Self::ResetError => "ResetError",
            Self::PauseMotion => "PauseMotion",
            Self::ResumeMotion => "ResumeMotion",
            Self::ClearMotion => "ClearMotion",
            Self::GetStatusRobot => "GetStatusRobot",
            Self::GetJoints => "GetJoints",
            Self::GetPose => "GetPose",
            Self::GetRtJointPos => "GetRtJointPos",
            Self::GetRtCartPos => "GetRtCartPos",
            Self::GetRtTargetJointPos => "GetRtTargetJointPos",
            Self::GetRtTargetCartPos => "GetRtTargetCartPos",
            Self::GetRobotSerial => "GetRobotSerial",
            Self::GetFwVersionFull => "GetFwVersionFull",
            Self::GetRealTimeMonitoring => "GetRealTimeMonitoring",
            Self::GetMonitoringInterval => "GetMonitoringInterval",
            Self::GetCmdPendingCount => "GetCmdPendingCount",
            Self::SyncCmdQueue(_) => "SyncCmdQueue",
            Self::SetCheckpoint(_) => "SetCheckpoint",
            Self::SetVelTimeout(_) => "SetVelTimeout",
            Self::SetMonitoringInterval(_) => "SetMonitoringInterval",
            Self::SetCtrlPortMonitoring(_) => "SetCtrlPortMonitoring",
            Self::SetRealTimeMonitoring(_) => "SetRealTimeMonitoring",
            Self::SetRtc(_) => "SetRtc",
            Self::MoveJointsVel(_) => "MoveJointsVel",
            Self::MoveLinVelTrf(_) => "MoveLinVelTrf",
            Self::MoveLinVelWrf(_) => "MoveLinVelWrf",
            Self::Other { name, .. } => name.as_str(),
        }
    }

    /// Writes `Name` or `Name(a,b,...)` followed by NUL into `out`; returns the bytes written
    /// (terminator included).
    ///
    /// Decimals are written with up to six decimals, trailing zeros trimmed; NaN, ±inf and
    /// |x| > [`MAX_ABS`](super::MAX_ABS) are refused with the argument index. On error the
    /// contents of `out` are unspecified.
    ///
    /// ```
    /// use endoctl::meca500::protocol::Command;
    /// let mut buf = [0u8; 64];
    /// let n = Command::MoveJointsVel([10.0, 0.0, 0.0, 0.0, 0.0, -20.0]).encode(&mut buf)?;
    /// assert_eq!(&buf[..n], b"MoveJointsVel(10,0,0,0,0,-20)\0");
    /// # Ok::<(), endoctl::meca500::protocol::EncodeError>(())
    /// ```
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        let mut w = Writer::new(out);
        if let Self::Other { name, args } = self {
            check_name(name)?;
            if let Some(index) = args.bytes().position(|b| !(0x20..0x7f).contains(&b)) {
                return Err(EncodeError::InvalidChar { index });
            }
            w.bytes(name.as_bytes());
            if !args.is_empty() {
                w.byte(b'(');
                w.bytes(args.as_bytes());
                w.byte(b')');
            }
            return w.finish();
        }
        w.bytes(self.name().as_bytes());
        match self {
            Self::SyncCmdQueue(n) | Self::SetCheckpoint(n) => {
                w.byte(b'(');
                w.uint(u64::from(*n));
                w.byte(b')');
            }
            Self::SetRtc(t) => {
                w.byte(b'(');
                w.uint(*t);
                w.byte(b')');
            }
            Self::SetVelTimeout(t) | Self::SetMonitoringInterval(t) => {
                w.byte(b'(');
                w.float(*t, 0)?;
                w.byte(b')');
            }
            Self::SetCtrlPortMonitoring(on) => {
                w.bytes(if *on { b"(1)" } else { b"(0)" });
            }
            Self::SetRealTimeMonitoring(codes) => {
                w.byte(b'(');
                for (i, c) in codes.iter().enumerate() {
                    if i > 0 {
                        w.byte(b',');
                    }
                    w.uint(u64::from(*c));
                }
                w.byte(b')');
            }
            Self::MoveJointsVel(v) | Self::MoveLinVelTrf(v) | Self::MoveLinVelWrf(v) => {
                w.byte(b'(');
                w.floats(v, 0)?;
                w.byte(b')');
            }
            _ => {}
        }
        w.finish()
    }

    /// Parses one command frame (terminator excluded).
    ///
    /// Surrounding whitespace and `\r` are ignored, one leading `-` (mecademicpy's background
    /// prefix) is stripped, names are case-insensitive. Known commands get their argument count
    /// and types checked; any other well-formed `Name(args)` becomes [`Command::Other`].
    ///
    /// ```
    /// use endoctl::meca500::protocol::Command;
    /// assert_eq!(
    ///     Command::parse(b"-SetCtrlPortMonitoring(1)"),
    ///     Ok(Command::SetCtrlPortMonitoring(true))
    /// );
    /// assert_eq!(Command::parse(b"home\r"), Ok(Command::Home));
    /// ```
    pub fn parse(frame: &[u8]) -> Result<Command, ParseError> {
        if let Some(index) = frame.iter().position(|b| !b.is_ascii()) {
            return Err(ParseError::NonAscii { index });
        }
        let text = core::str::from_utf8(frame).map_err(|_| ParseError::BadSyntax)?;
        let text = text.trim();
        if text.is_empty() {
            return Err(ParseError::Empty);
        }
        let text = text.strip_prefix('-').unwrap_or(text);
        if text.bytes().any(|b| b.is_ascii_control()) {
            return Err(ParseError::BadSyntax);
        }
        let (name, args) = match text.split_once('(') {
            Some((name, rest)) => {
                let args = rest.strip_suffix(')').ok_or(ParseError::BadSyntax)?;
                (name.trim_end(), Some(args.trim()))
            }
            None => (text, None),
        };
        if !is_identifier(name) {
            return Err(ParseError::BadSyntax);
        }
        if name.len() > MAX_NAME {
            return Err(ParseError::TooLong { len: name.len() });
        }
        let mut lower = [0u8; MAX_NAME];
        for (dst, src) in lower.iter_mut().zip(name.bytes()) {
            *dst = src.to_ascii_lowercase();
        }
        let lower = lower
            .get(..name.len())
            .and_then(|l| core::str::from_utf8(l).ok())
            .ok_or(ParseError::BadSyntax)?;
        let list = args.unwrap_or("");
        let count = field_count(list);
        let no_args = |cmd: Command| expect_args(count, 0).map(|()| cmd);
        let first = fields(list).next().map_or("", |(_, s)| s);
        let one = |make: &dyn Fn(&str) -> Result<Command, ParseError>| {
            expect_args(count, 1)?;
            make(first)
        };
        match lower {
            "activaterobot" => no_args(Self::ActivateRobot),
            "deactivaterobot" => no_args(Self::DeactivateRobot),
            "home" => no_args(Self::Home),
            "reseterror" => no_args(Self::ResetError),
            "pausemotion" => no_args(Self::PauseMotion),
            "resumemotion" => no_args(Self::ResumeMotion),
            "clearmotion" => no_args(Self::ClearMotion),
            "getstatusrobot" => no_args(Self::GetStatusRobot),
            "getjoints" => no_args(Self::GetJoints),
            "getpose" => no_args(Self::GetPose),
            "getrtjointpos" => no_args(Self::GetRtJointPos),
            "getrtcartpos" => no_args(Self::GetRtCartPos),
            "getrttargetjointpos" => no_args(Self::GetRtTargetJointPos),
            "getrttargetcartpos" => no_args(Self::GetRtTargetCartPos),
            "getrobotserial" => no_args(Self::GetRobotSerial),
            "getfwversionfull" => no_args(Self::GetFwVersionFull),
            "getrealtimemonitoring" => no_args(Self::GetRealTimeMonitoring),
            "getmonitoringinterval" => no_args(Self::GetMonitoringInterval),
            "getcmdpendingcount" => no_args(Self::GetCmdPendingCount),
            "synccmdqueue" => one(&|s| parse_uint(s, 0).map(Self::SyncCmdQueue)),
            "setcheckpoint" => one(&|s| parse_uint(s, 0).map(Self::SetCheckpoint)),
            "setrtc" => one(&|s| parse_uint(s, 0).map(Self::SetRtc)),
            "setveltimeout" => one(&|s| parse_float(s, 0).map(Self::SetVelTimeout)),
            "setmonitoringinterval" => one(&|s| parse_float(s, 0).map(Self::SetMonitoringInterval)),
            "setctrlportmonitoring" => one(&|s| parse_flag(s, 0).map(Self::SetCtrlPortMonitoring)),
            "setrealtimemonitoring" => {
                let mut codes = Vec::new();
                for (i, s) in fields(list) {
                    let c = parse_uint(s, i)?;
                    codes.push(c).map_err(|_| ParseError::TooManyValues {
                        max: MAX_CODES as u8,
                    })?;
                }
                Ok(Self::SetRealTimeMonitoring(codes))
            }
            "movejointsvel" | "movelinveltrf" | "movelinvelwrf" => {
                expect_args(count, 6)?;
                let v = parse_floats::<6>(&mut fields(list))?;
                Ok(match lower {
                    "movejointsvel" => Self::MoveJointsVel(v),
                    "movelinveltrf" => Self::MoveLinVelTrf(v),
                    _ => Self::MoveLinVelWrf(v),
                })
            }
            _ => {
                let name =
                    String::try_from(name).map_err(|_| ParseError::TooLong { len: name.len() })?;
                let args =
                    String::try_from(list).map_err(|_| ParseError::TooLong { len: list.len() })?;
                Ok(Self::Other { name, args })
            }
        }
    }
}

fn expect_args(found: usize, expected: u8) -> Result<(), ParseError> {
    if found == usize::from(expected) {
        Ok(())
    } else {
        Err(ParseError::ArgCount {
            expected,
            found: super::text::sat_u8(found),
        })
    }
}

/// ASCII letter first, then letters, digits or `_`.
fn is_identifier(name: &str) -> bool {
    let mut bytes = name.bytes();
    bytes.next().is_some_and(|b| b.is_ascii_alphabetic())
        && bytes.all(|b| b.is_ascii_alphanumeric() || b == b'_')
}

fn check_name(name: &str) -> Result<(), EncodeError> {
    if is_identifier(name) {
        return Ok(());
    }
    let index = name
        .bytes()
        .enumerate()
        .position(|(i, b)| {
            !(b.is_ascii_alphanumeric() || b == b'_') || (i == 0 && !b.is_ascii_alphabetic())
        })
        .unwrap_or(0);
    Err(EncodeError::InvalidChar { index })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn enc(c: &Command) -> std::string::String {
        let mut buf = [0u8; 256];
        let n = c.encode(&mut buf).unwrap();
        assert_eq!(buf[n - 1], 0, "NUL terminated");
        std::string::String::from_utf8(buf[..n - 1].to_vec()).unwrap()
    }

    fn codes(c: &[u16]) -> Vec<u16, MAX_CODES> {
        Vec::from_slice(c).unwrap()
    }

    fn all() -> std::vec::Vec<(Command, &'static str)> {
        use Command::*;
        vec![
            (ActivateRobot, "ActivateRobot"),
            (DeactivateRobot, "DeactivateRobot"),
            (Home, "Home"),
            (ResetError, "ResetError"),
            (PauseMotion, "PauseMotion"),
            (ResumeMotion, "ResumeMotion"),
            (ClearMotion, "ClearMotion"),
            (GetStatusRobot, "GetStatusRobot"),
            (GetJoints, "GetJoints"),
            (GetPose, "GetPose"),
            (GetRtJointPos, "GetRtJointPos"),
            (GetRtCartPos, "GetRtCartPos"),
            (GetRtTargetJointPos, "GetRtTargetJointPos"),
            (GetRtTargetCartPos, "GetRtTargetCartPos"),
            (GetRobotSerial, "GetRobotSerial"),
            (GetFwVersionFull, "GetFwVersionFull"),
            (GetRealTimeMonitoring, "GetRealTimeMonitoring"),
            (GetMonitoringInterval, "GetMonitoringInterval"),
            (GetCmdPendingCount, "GetCmdPendingCount"),
            (SyncCmdQueue(7), "SyncCmdQueue(7)"),
            (SetCheckpoint(4294967295), "SetCheckpoint(4294967295)"),
            (SetVelTimeout(0.05), "SetVelTimeout(0.05)"),
            (SetMonitoringInterval(0.015), "SetMonitoringInterval(0.015)"),
            (SetCtrlPortMonitoring(true), "SetCtrlPortMonitoring(1)"),
            (SetCtrlPortMonitoring(false), "SetCtrlPortMonitoring(0)"),
            (
                SetRealTimeMonitoring(codes(&[2210, 2211])),
                "SetRealTimeMonitoring(2210,2211)",
            ),
            (SetRealTimeMonitoring(codes(&[])), "SetRealTimeMonitoring()"),
            (SetRtc(1_700_000_000), "SetRtc(1700000000)"),
            (
                MoveJointsVel([10.0, 0.0, 0.0, 0.0, 0.0, -20.0]),
                "MoveJointsVel(10,0,0,0,0,-20)",
            ),
            (
                MoveLinVelTrf([0.5, -1.25, 3.0, 0.000001, 0.0, 300.0]),
                "MoveLinVelTrf(0.5,-1.25,3,0.000001,0,300)",
            ),
            (
                MoveLinVelWrf([1000.0, 0.0, -0.1, 0.0, 0.0, 1.5]),
                "MoveLinVelWrf(1000,0,-0.1,0,0,1.5)",
            ),
            (
                Other {
                    name: String::try_from("SetJointVel").unwrap(),
                    args: String::try_from("25").unwrap(),
                },
                "SetJointVel(25)",
            ),
            (
                Other {
                    name: String::try_from("GetRtJointVel").unwrap(),
                    args: String::new(),
                },
                "GetRtJointVel",
            ),
        ]
    }

    #[test]
    fn every_command_encodes_and_parses_back() {
        for (cmd, text) in all() {
            assert_eq!(enc(&cmd), text);
            assert_eq!(Command::parse(text.as_bytes()), Ok(cmd.clone()), "{text}");
            let dashed = std::format!("-{text}");
            assert_eq!(
                Command::parse(dashed.as_bytes()),
                Ok(cmd.clone()),
                "{dashed}"
            );
            let spaced = std::format!("  {}\r\n", text.to_ascii_lowercase());
            let parsed = Command::parse(spaced.as_bytes()).unwrap();
            if let Command::Other { name, args } = &cmd {
                // Unknown names are kept as received.
                let lower = name.to_ascii_lowercase();
                assert!(
                    matches!(parsed, Command::Other { name: n, args: a } if n == lower.as_str() && a == *args)
                );
            } else {
                assert_eq!(parsed, cmd, "{spaced}");
            }
        }
    }

    #[test]
    fn mecademicpy_connect_exchange() {
        use Command::*;
        let cases: [(&[u8], Command); 9] = [
            (b"-GetRobotSerial", GetRobotSerial),
            (b"-GetFwVersionFull", GetFwVersionFull),
            (b"-GetRealTimeMonitoring", GetRealTimeMonitoring),
            (b"-GetMonitoringInterval", GetMonitoringInterval),
            (b"-SetRtc(1712345678)", SetRtc(1712345678)),
            (b"-SetCtrlPortMonitoring(1)", SetCtrlPortMonitoring(true)),
            (b"ActivateRobot", ActivateRobot),
            (b"Home", Home),
            (
                b"MoveJointsVel(10,0,0,0,0,-20)",
                MoveJointsVel([10.0, 0.0, 0.0, 0.0, 0.0, -20.0]),
            ),
        ];
        for (text, cmd) in cases {
            assert_eq!(Command::parse(text), Ok(cmd));
        }
        assert_eq!(Command::parse(b"SetCheckpoint(3)"), Ok(SetCheckpoint(3)));
        assert_eq!(Command::parse(b"-SyncCmdQueue(12)"), Ok(SyncCmdQueue(12)));
        assert_eq!(Command::parse(b"GetRtJointPos"), Ok(GetRtJointPos));
        assert_eq!(Command::parse(b""), Err(ParseError::Empty));
    }

    #[test]
    fn tolerant_syntax() {
        assert_eq!(Command::parse(b"Home()"), Ok(Command::Home));
        assert_eq!(
            Command::parse(b" movejointsvel ( 1, 2 ,3,4,5, 6 ) "),
            Ok(Command::MoveJointsVel([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]))
        );
        assert_eq!(
            Command::parse(b"SETVELTIMEOUT(5e-2)"),
            Ok(Command::SetVelTimeout(0.05))
        );
    }

    #[test]
    fn every_parse_error() {
        use ParseError::*;
        let cases: [(&[u8], ParseError); 19] = [
            (b"   \r", Empty),
            (b"-", BadSyntax),
            (b"--Home", BadSyntax),
            (b"Home(", BadSyntax),
            (b"Home)", BadSyntax),
            (b"1Home", BadSyntax),
            (b"Ho me", BadSyntax),
            (b"Ho\x01me", BadSyntax),
            (b"(1,2)", BadSyntax),
            (b"Home\xc3\xa9", NonAscii { index: 4 }),
            (
                b"Home(1)",
                ArgCount {
                    expected: 0,
                    found: 1,
                },
            ),
            (
                b"MoveJointsVel(1,2,3,4,5)",
                ArgCount {
                    expected: 6,
                    found: 5,
                },
            ),
            (
                b"MoveJointsVel(1,2,3,4,5,6,7)",
                ArgCount {
                    expected: 6,
                    found: 7,
                },
            ),
            (b"MoveJointsVel(1,2,x,4,5,6)", NotNumeric { field: 2 }),
            (b"MoveJointsVel(1,2,3,4,5,nan)", NonFinite { field: 5 }),
            (b"MoveLinVelWrf(1,2,3,4,2e9,6)", OutOfRange { field: 4 }),
            (b"SetCtrlPortMonitoring(2)", OutOfRange { field: 0 }),
            (
                b"SyncCmdQueue()",
                ArgCount {
                    expected: 1,
                    found: 0,
                },
            ),
            (b"SetRtc(-5)", NotNumeric { field: 0 }),
        ];
        for (text, err) in cases {
            assert_eq!(
                Command::parse(text),
                Err(err),
                "{:?}",
                core::str::from_utf8(text)
            );
        }
        let many = b"SetRealTimeMonitoring(1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17)";
        assert_eq!(Command::parse(many), Err(TooManyValues { max: 16 }));
        let long_name = [b'A'; 33];
        assert_eq!(Command::parse(&long_name), Err(TooLong { len: 33 }));
        let mut long_args = std::vec::Vec::from(&b"Foo("[..]);
        long_args.extend([b'1'; 161]);
        long_args.push(b')');
        assert_eq!(Command::parse(&long_args), Err(TooLong { len: 161 }));
    }

    #[test]
    fn every_encode_error() {
        let mut small = [0u8; 4];
        assert_eq!(
            Command::Home.encode(&mut small),
            Err(EncodeError::BufferTooSmall { needed: 5 })
        );
        let mut exact = [0u8; 5];
        assert_eq!(Command::Home.encode(&mut exact), Ok(5));
        let mut buf = [0u8; 128];
        let v = [0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0];
        assert_eq!(
            Command::MoveJointsVel(v).encode(&mut buf),
            Err(EncodeError::NonFinite { index: 2 })
        );
        let v = [0.0, 0.0, 0.0, f64::NEG_INFINITY, 0.0, 0.0];
        assert_eq!(
            Command::MoveLinVelTrf(v).encode(&mut buf),
            Err(EncodeError::NonFinite { index: 3 })
        );
        let v = [0.0, 0.0, 0.0, 0.0, 0.0, 1.5e9];
        assert_eq!(
            Command::MoveLinVelWrf(v).encode(&mut buf),
            Err(EncodeError::OutOfRange { index: 5 })
        );
        assert_eq!(
            Command::SetVelTimeout(f64::NAN).encode(&mut buf),
            Err(EncodeError::NonFinite { index: 0 })
        );
        let bad_name = Command::Other {
            name: String::try_from("Get Joints").unwrap(),
            args: String::new(),
        };
        assert_eq!(
            bad_name.encode(&mut buf),
            Err(EncodeError::InvalidChar { index: 3 })
        );
        let bad_args = Command::Other {
            name: String::try_from("Foo").unwrap(),
            args: String::try_from("1\n2").unwrap(),
        };
        assert_eq!(
            bad_args.encode(&mut buf),
            Err(EncodeError::InvalidChar { index: 1 })
        );
    }
}
