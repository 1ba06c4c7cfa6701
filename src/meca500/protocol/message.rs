//! Robot → client messages: `[NNNN][payload]`, NUL terminated (docs/meca500.md, "Framing" and
//! "Real-time feed codes").

use heapless::{String, Vec};

use super::command::MAX_CODES;
use super::text::{
    Writer, field_count, fields, parse_flag, parse_float, parse_floats, parse_uint, sat_u8,
};
use super::{EncodeError, ParseError};

/// Capacity of [`Payload::Text`], bytes. Longer texts are truncated when parsed (the code is
/// the stable part of a message, the text may change).
pub const MAX_TEXT: usize = 160;

/// The robot state tuple of `[2007][as,hs,sm,es,pm,eob,eom]`. mecademicpy takes
/// activated/homed/error/paused only from this message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RobotStatus {
    /// Motors powered (`ActivateRobot` done).
    pub activated: bool,
    /// Joints homed.
    pub homed: bool,
    /// Simulation mode (motors not moved).
    pub simulation: bool,
    /// The robot is in error; motion commands are refused until `ResetError`.
    pub error: bool,
    /// Motion paused.
    pub paused: bool,
    /// End of block: the motion queue is empty.
    pub end_of_block: bool,
    /// End of movement: the robot is not moving.
    pub end_of_movement: bool,
}

impl RobotStatus {
    /// The seven flags in wire order (activated, homed, simulation, error, paused, end of
    /// block, end of movement).
    ///
    /// ```
    /// use endoctl::meca500::protocol::RobotStatus;
    /// let s = RobotStatus { activated: true, ..RobotStatus::default() };
    /// assert_eq!(s.flags()[0], true);
    /// assert_eq!(RobotStatus::from_flags(s.flags()), s);
    /// ```
    pub fn flags(&self) -> [bool; 7] {
        [
            self.activated,
            self.homed,
            self.simulation,
            self.error,
            self.paused,
            self.end_of_block,
            self.end_of_movement,
        ]
    }

    /// Builds the status from the seven flags in wire order (see [`flags`](Self::flags)).
    ///
    /// ```
    /// use endoctl::meca500::protocol::RobotStatus;
    /// let s = RobotStatus::from_flags([true, true, false, false, false, true, true]);
    /// assert!(s.homed && s.end_of_movement && !s.error);
    /// ```
    pub fn from_flags(f: [bool; 7]) -> Self {
        let [
            activated,
            homed,
            simulation,
            error,
            paused,
            end_of_block,
            end_of_movement,
        ] = f;
        Self {
            activated,
            homed,
            simulation,
            error,
            paused,
            end_of_block,
            end_of_movement,
        }
    }
}

/// The decoded payload of a [`Message`]; which variant a code carries is fixed (see
/// [`Message::parse`]).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Payload {
    /// 2007: robot status.
    Status(RobotStatus),
    /// 2026: joint positions, degrees.
    Joints([f64; 6]),
    /// 2027: flange pose x, y, z (mm) and α, β, γ (degrees, Mecademic mobile Euler XYZ).
    Pose([f64; 6]),
    /// 2200 (target), 2210 (measured): timestamped joint positions.
    TimedJoints {
        /// Robot timestamp, µs.
        t_us: u64,
        /// Joint positions, degrees.
        q_deg: [f64; 6],
    },
    /// 2201 (target), 2211 (measured): timestamped flange pose.
    TimedPose {
        /// Robot timestamp, µs.
        t_us: u64,
        /// x, y, z (mm) and α, β, γ (degrees, mobile Euler XYZ).
        pose: [f64; 6],
    },
    /// 2230: end-of-cycle timestamp, µs.
    Timestamp(u64),
    /// 2097 (`SyncCmdQueue` reply), 3030 (checkpoint reached): the id sent by the client.
    Id(u32),
    /// 2117: the enabled optional feed codes.
    Codes(Vec<u16, MAX_CODES>),
    /// 2116: monitoring interval, s.
    Seconds(f64),
    /// Every other code (1xxx errors, 3xxx events, other replies): the text, ASCII.
    Text(String<MAX_TEXT>),
}

/// Payload shape required by a code.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Status,
    Joints,
    Pose,
    TimedJoints,
    TimedPose,
    Timestamp,
    Id,
    Codes,
    Seconds,
    Text,
}

fn kind_of(code: u16) -> Kind {
    match code {
        2007 => Kind::Status,
        2026 => Kind::Joints,
        2027 => Kind::Pose,
        2200 | 2210 => Kind::TimedJoints,
        2201 | 2211 => Kind::TimedPose,
        2230 => Kind::Timestamp,
        2097 | 3030 => Kind::Id,
        2117 => Kind::Codes,
        2116 => Kind::Seconds,
        _ => Kind::Text,
    }
}

impl Payload {
    fn kind(&self) -> Kind {
        match self {
            Self::Status(_) => Kind::Status,
            Self::Joints(_) => Kind::Joints,
            Self::Pose(_) => Kind::Pose,
            Self::TimedJoints { .. } => Kind::TimedJoints,
            Self::TimedPose { .. } => Kind::TimedPose,
            Self::Timestamp(_) => Kind::Timestamp,
            Self::Id(_) => Kind::Id,
            Self::Codes(_) => Kind::Codes,
            Self::Seconds(_) => Kind::Seconds,
            Self::Text(_) => Kind::Text,
        }
    }
}

/// A message from the robot: a code and its decoded payload.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Message {
    /// The message code: 1000–1999 command errors, 2000–2999 replies and feedback, 3000–3999
    /// events.
    pub code: u16,
    /// The payload, of the kind the code requires.
    pub payload: Payload,
}

impl Message {
    /// A message with a payload checked against the code (for example 2007 needs
    /// [`Payload::Status`], 1xxx/3xxx need [`Payload::Text`] except 3030).
    ///
    /// ```
    /// use endoctl::meca500::protocol::{Message, Payload};
    /// let m = Message::new(2230, Payload::Timestamp(15_000))?;
    /// assert_eq!(m.code, 2230);
    /// assert!(Message::new(2007, Payload::Timestamp(0)).is_err());
    /// # Ok::<(), endoctl::meca500::protocol::EncodeError>(())
    /// ```
    pub fn new(code: u16, payload: Payload) -> Result<Self, EncodeError> {
        if payload.kind() != kind_of(code) {
            return Err(EncodeError::PayloadMismatch { code });
        }
        if let Payload::Text(t) = &payload {
            check_text(t)?;
        }
        Ok(Self { code, payload })
    }

    /// A text message (errors, events, replies such as `[2000][Motors activated.]`).
    /// Refuses texts over [`MAX_TEXT`] bytes, non-ASCII or NUL bytes, and codes that carry a
    /// numeric payload.
    ///
    /// ```
    /// use endoctl::meca500::protocol::Message;
    /// let m = Message::text(3000, "Connected to Meca500 R3 v9.3.0")?;
    /// let mut buf = [0u8; 64];
    /// let n = m.encode(&mut buf)?;
    /// assert_eq!(&buf[..n], b"[3000][Connected to Meca500 R3 v9.3.0]\0");
    /// # Ok::<(), endoctl::meca500::protocol::EncodeError>(())
    /// ```
    pub fn text(code: u16, text: &str) -> Result<Self, EncodeError> {
        let t = String::try_from(text).map_err(|_| EncodeError::TooLong)?;
        Self::new(code, Payload::Text(t))
    }

    /// `true` for a command error, codes 1000–1999.
    ///
    /// ```
    /// use endoctl::meca500::protocol::Message;
    /// assert!(Message::text(1005, "The robot is not activated.")?.is_error());
    /// # Ok::<(), endoctl::meca500::protocol::EncodeError>(())
    /// ```
    pub fn is_error(&self) -> bool {
        (1000..=1999).contains(&self.code)
    }

    /// `true` for a status event, codes 3000–3999.
    ///
    /// ```
    /// use endoctl::meca500::protocol::Message;
    /// assert!(Message::text(3070, "E-stop")?.is_event());
    /// # Ok::<(), endoctl::meca500::protocol::EncodeError>(())
    /// ```
    pub fn is_event(&self) -> bool {
        (3000..=3999).contains(&self.code)
    }

    /// Writes `[code][payload]` followed by NUL into `out`; returns the bytes written
    /// (terminator included). Decimals get up to six decimals, trailing zeros trimmed; a
    /// non-finite or out-of-range value, a text the frame cannot carry or a payload of the
    /// wrong kind for the code is refused. On error the contents of `out` are unspecified.
    ///
    /// ```
    /// use endoctl::meca500::protocol::{Message, Payload};
    /// let m = Message::new(2210, Payload::TimedJoints { t_us: 15_000, q_deg: [0.0, 0.0, 0.0, 0.0, 90.0, -0.5] })?;
    /// let mut buf = [0u8; 64];
    /// let n = m.encode(&mut buf)?;
    /// assert_eq!(&buf[..n], b"[2210][15000,0,0,0,0,90,-0.5]\0");
    /// # Ok::<(), endoctl::meca500::protocol::EncodeError>(())
    /// ```
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        if self.payload.kind() != kind_of(self.code) {
            return Err(EncodeError::PayloadMismatch { code: self.code });
        }
        let mut w = Writer::new(out);
        w.byte(b'[');
        w.uint(u64::from(self.code));
        w.bytes(b"][");
        match &self.payload {
            Payload::Status(s) => {
                for (i, f) in s.flags().iter().enumerate() {
                    if i > 0 {
                        w.byte(b',');
                    }
                    w.byte(if *f { b'1' } else { b'0' });
                }
            }
            Payload::Joints(v) | Payload::Pose(v) => w.floats(v, 0)?,
            Payload::TimedJoints { t_us, q_deg: v } | Payload::TimedPose { t_us, pose: v } => {
                w.uint(*t_us);
                w.byte(b',');
                w.floats(v, 1)?;
            }
            Payload::Timestamp(t) => w.uint(*t),
            Payload::Id(id) => w.uint(u64::from(*id)),
            Payload::Codes(codes) => {
                for (i, c) in codes.iter().enumerate() {
                    if i > 0 {
                        w.byte(b',');
                    }
                    w.uint(u64::from(*c));
                }
            }
            Payload::Seconds(s) => w.float(*s, 0)?,
            Payload::Text(t) => {
                check_text(t)?;
                w.bytes(t.as_bytes());
            }
        }
        w.byte(b']');
        w.finish()
    }

    /// Parses one message frame (terminator excluded; surrounding whitespace ignored).
    ///
    /// Payloads by code, with exact field counts: 2007 seven 0/1 flags; 2026, 2027 six
    /// decimals; 2200, 2201, 2210, 2211 an integer µs timestamp and six decimals (firmware 9
    /// always sends the timestamp); 2230 one integer; 2097, 3030 one `u32`; 2117 up to 16 codes;
    /// 2116 one decimal; every other code (1xxx, 3xxx, unknown) the raw text, truncated to
    /// [`MAX_TEXT`] bytes. Decimals must be finite with |x| ≤ [`MAX_ABS`](super::MAX_ABS).
    ///
    /// ```
    /// use endoctl::meca500::protocol::{Message, Payload, RobotStatus};
    /// let m = Message::parse(b"[2007][1,1,0,0,0,1,1]")?;
    /// let s = RobotStatus::from_flags([true, true, false, false, false, true, true]);
    /// assert_eq!(m.payload, Payload::Status(s));
    /// # Ok::<(), endoctl::meca500::protocol::ParseError>(())
    /// ```
    pub fn parse(frame: &[u8]) -> Result<Message, ParseError> {
        if let Some(index) = frame.iter().position(|b| !b.is_ascii()) {
            return Err(ParseError::NonAscii { index });
        }
        if frame.contains(&0) {
            return Err(ParseError::BadSyntax);
        }
        let text = core::str::from_utf8(frame).map_err(|_| ParseError::BadSyntax)?;
        let text = text.trim();
        if text.is_empty() {
            return Err(ParseError::Empty);
        }
        let rest = text.strip_prefix('[').ok_or(ParseError::MissingBracket)?;
        let (code, rest) = rest.split_once(']').ok_or(ParseError::MissingBracket)?;
        if code.is_empty() || !code.bytes().all(|b| b.is_ascii_digit()) {
            return Err(ParseError::BadCode);
        }
        let code: u16 = code.parse().map_err(|_| ParseError::BadCode)?;
        let payload = rest
            .strip_prefix('[')
            .and_then(|r| r.strip_suffix(']'))
            .ok_or(ParseError::MissingBracket)?;
        let kind = kind_of(code);
        let count = field_count(payload);
        let need = |expected: u8| {
            if count == usize::from(expected) {
                Ok(())
            } else {
                Err(ParseError::FieldCount {
                    code,
                    expected,
                    found: sat_u8(count),
                })
            }
        };
        let mut it = fields(payload);
        let mut first = || it.next().map_or("", |(_, s)| s);
        let payload = match kind {
            Kind::Status => {
                need(7)?;
                let mut f = [false; 7];
                for (slot, (i, s)) in f.iter_mut().zip(fields(payload)) {
                    *slot = parse_flag(s, i)?;
                }
                Payload::Status(RobotStatus::from_flags(f))
            }
            Kind::Joints => {
                need(6)?;
                Payload::Joints(parse_floats(&mut fields(payload))?)
            }
            Kind::Pose => {
                need(6)?;
                Payload::Pose(parse_floats(&mut fields(payload))?)
            }
            Kind::TimedJoints | Kind::TimedPose => {
                need(7)?;
                let mut it = fields(payload);
                let t_us = parse_uint(it.next().map_or("", |(_, s)| s), 0)?;
                let v = parse_floats(&mut it)?;
                if kind == Kind::TimedJoints {
                    Payload::TimedJoints { t_us, q_deg: v }
                } else {
                    Payload::TimedPose { t_us, pose: v }
                }
            }
            Kind::Timestamp => {
                need(1)?;
                Payload::Timestamp(parse_uint(first(), 0)?)
            }
            Kind::Id => {
                need(1)?;
                Payload::Id(parse_uint(first(), 0)?)
            }
            Kind::Seconds => {
                need(1)?;
                Payload::Seconds(parse_float(first(), 0)?)
            }
            Kind::Codes => {
                let mut codes = Vec::new();
                for (i, s) in fields(payload) {
                    codes
                        .push(parse_uint(s, i)?)
                        .map_err(|_| ParseError::TooManyValues {
                            max: MAX_CODES as u8,
                        })?;
                }
                Payload::Codes(codes)
            }
            Kind::Text => {
                let cut = payload.get(..MAX_TEXT).unwrap_or(payload);
                let mut t = String::new();
                // `cut` holds at most MAX_TEXT ASCII bytes: it fits.
                t.push_str(cut).map_err(|_| ParseError::BadSyntax)?;
                Payload::Text(t)
            }
        };
        Ok(Message { code, payload })
    }
}

/// A message text must be ASCII without NUL (it would end the frame).
fn check_text(t: &str) -> Result<(), EncodeError> {
    match t.bytes().position(|b| b == 0 || !b.is_ascii()) {
        Some(index) => Err(EncodeError::InvalidChar { index }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn enc(m: &Message) -> std::string::String {
        let mut buf = [0u8; 512];
        let n = m.encode(&mut buf).unwrap();
        assert_eq!(buf[n - 1], 0);
        std::string::String::from_utf8(buf[..n - 1].to_vec()).unwrap()
    }

    fn msg(code: u16, payload: Payload) -> Message {
        Message::new(code, payload).unwrap()
    }

    fn text(code: u16, t: &str) -> Message {
        Message::text(code, t).unwrap()
    }

    fn all() -> std::vec::Vec<(Message, &'static str)> {
        let ready = RobotStatus::from_flags([true, true, false, false, false, true, true]);
        let q = [10.0, 0.0, 15.0, 0.0, -20.0, -50.0];
        let p = [190.0, 0.0, 308.0, 0.0, 90.0, 0.000001];
        vec![
            (
                text(3000, "Connected to Meca500 R3 v9.3.0"),
                "[3000][Connected to Meca500 R3 v9.3.0]",
            ),
            (text(2083, "m500-00000001"), "[2083][m500-00000001]"),
            (text(2082, "9.3.0.1213-sim"), "[2082][9.3.0.1213-sim]"),
            (msg(2117, Payload::Codes(Vec::new())), "[2117][]"),
            (
                msg(
                    2117,
                    Payload::Codes(Vec::from_slice(&[2210, 2211]).unwrap()),
                ),
                "[2117][2210,2211]",
            ),
            (msg(2116, Payload::Seconds(0.015)), "[2116][0.015]"),
            (
                text(2096, "Monitoring on control port enabled"),
                "[2096][Monitoring on control port enabled]",
            ),
            (msg(2007, Payload::Status(ready)), "[2007][1,1,0,0,0,1,1]"),
            (
                msg(2007, Payload::Status(RobotStatus::default())),
                "[2007][0,0,0,0,0,0,0]",
            ),
            (text(2000, "Motors activated."), "[2000][Motors activated.]"),
            (text(2002, "Homing done."), "[2002][Homing done.]"),
            (msg(3030, Payload::Id(3)), "[3030][3]"),
            (msg(2097, Payload::Id(12)), "[2097][12]"),
            (
                msg(
                    2200,
                    Payload::TimedJoints {
                        t_us: 15_000,
                        q_deg: q,
                    },
                ),
                "[2200][15000,10,0,15,0,-20,-50]",
            ),
            (
                msg(
                    2210,
                    Payload::TimedJoints {
                        t_us: u64::MAX,
                        q_deg: q,
                    },
                ),
                "[2210][18446744073709551615,10,0,15,0,-20,-50]",
            ),
            (
                msg(2201, Payload::TimedPose { t_us: 0, pose: p }),
                "[2201][0,190,0,308,0,90,0.000001]",
            ),
            (
                msg(2211, Payload::TimedPose { t_us: 1, pose: p }),
                "[2211][1,190,0,308,0,90,0.000001]",
            ),
            (msg(2230, Payload::Timestamp(15_000)), "[2230][15000]"),
            (msg(2026, Payload::Joints(q)), "[2026][10,0,15,0,-20,-50]"),
            (
                msg(2027, Payload::Pose(p)),
                "[2027][190,0,308,0,90,0.000001]",
            ),
            (
                text(1005, "The robot is not activated."),
                "[1005][The robot is not activated.]",
            ),
            (
                text(
                    3001,
                    "Another user is already connected, closing connection.",
                ),
                "[3001][Another user is already connected, closing connection.]",
            ),
            (text(2044, ""), "[2044][]"),
            (text(3003, "[weird] text"), "[3003][[weird] text]"),
        ]
    }

    #[test]
    fn every_payload_encodes_and_parses_back() {
        for (m, s) in all() {
            assert_eq!(enc(&m), s);
            assert_eq!(Message::parse(s.as_bytes()), Ok(m.clone()), "{s}");
            let padded = std::format!(" {s}\r\n");
            assert_eq!(Message::parse(padded.as_bytes()), Ok(m), "{s}");
        }
    }

    #[test]
    fn classification() {
        assert!(text(1000, "Buffer full").is_error());
        assert!(text(1999, "").is_error());
        assert!(!text(2000, "").is_error());
        assert!(!text(999, "").is_error());
        assert!(text(3005, "Motion error").is_event());
        assert!(msg(3030, Payload::Id(1)).is_event());
        assert!(!msg(2007, Payload::Status(RobotStatus::default())).is_event());
        assert!(!text(4000, "").is_event());
    }

    #[test]
    fn tolerant_numbers() {
        let m = Message::parse(b"[2200][15000, 1.123456789, -2, 3e1, 0, .5, 5.]").unwrap();
        let Payload::TimedJoints { t_us, q_deg } = m.payload else {
            panic!()
        };
        assert_eq!(t_us, 15000);
        assert_eq!(q_deg, [1.123456789, -2.0, 30.0, 0.0, 0.5, 5.0]);
    }

    #[test]
    fn long_text_is_truncated_keeping_the_code() {
        let long = std::format!("[1001][{}]", "x".repeat(300));
        let m = Message::parse(long.as_bytes()).unwrap();
        assert_eq!(m.code, 1001);
        let Payload::Text(t) = m.payload else {
            panic!()
        };
        assert_eq!(t.len(), MAX_TEXT);
    }

    #[test]
    fn every_parse_error() {
        use ParseError::*;
        let cases: [(&[u8], ParseError); 27] = [
            (b"", Empty),
            (b" \r\n", Empty),
            (b"2007][1]", MissingBracket),
            (b"[2007", MissingBracket),
            (b"[2007]", MissingBracket),
            (b"[2007]1,1,0,0,0,1,1]", MissingBracket),
            (b"[2007][1,1,0,0,0,1,1", MissingBracket),
            (b"[][x]", BadCode),
            (b"[20a7][x]", BadCode),
            (b"[-1][x]", BadCode),
            (b"[65536][x]", BadCode),
            (
                b"[2007][1,1,0,0,0,1]",
                FieldCount {
                    code: 2007,
                    expected: 7,
                    found: 6,
                },
            ),
            (
                b"[2007][]",
                FieldCount {
                    code: 2007,
                    expected: 7,
                    found: 0,
                },
            ),
            (b"[2007][1,1,0,0,0,1,2]", OutOfRange { field: 6 }),
            (b"[2007][1,1,0,x,0,1,1]", NotNumeric { field: 3 }),
            (
                b"[2200][1,2,3,4,5,6]",
                FieldCount {
                    code: 2200,
                    expected: 7,
                    found: 6,
                },
            ),
            (
                b"[2210][1,2,3,4,5,6,7,8]",
                FieldCount {
                    code: 2210,
                    expected: 7,
                    found: 8,
                },
            ),
            (b"[2201][1.5,2,3,4,5,6,7]", NotNumeric { field: 0 }),
            (b"[2211][1,2,3,4,5,6,inf]", NonFinite { field: 6 }),
            (b"[2026][1,2,3,4,5e9,6]", OutOfRange { field: 4 }),
            (b"[2027][1,2,3,4,5,]", NotNumeric { field: 5 }),
            (
                b"[2230][]",
                FieldCount {
                    code: 2230,
                    expected: 1,
                    found: 0,
                },
            ),
            (
                b"[2230][1,2]",
                FieldCount {
                    code: 2230,
                    expected: 1,
                    found: 2,
                },
            ),
            (b"[2230][18446744073709551616]", OutOfRange { field: 0 }),
            (b"[3030][-3]", NotNumeric { field: 0 }),
            (b"[2116][NaN]", NonFinite { field: 0 }),
            (b"[1001][caf\xc3\xa9]", NonAscii { index: 10 }),
        ];
        for (frame, err) in cases {
            assert_eq!(
                Message::parse(frame),
                Err(err),
                "{:?}",
                core::str::from_utf8(frame)
            );
        }
        assert_eq!(Message::parse(b"[1001][a\0b]"), Err(BadSyntax));
        let many = b"[2117][1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17]";
        assert_eq!(Message::parse(many), Err(TooManyValues { max: 16 }));
    }

    #[test]
    fn every_encode_error() {
        let mut buf = [0u8; 128];
        let bad = Message {
            code: 2026,
            payload: Payload::Joints([0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0]),
        };
        assert_eq!(
            bad.encode(&mut buf),
            Err(EncodeError::NonFinite { index: 1 })
        );
        let bad = Message {
            code: 2201,
            payload: Payload::TimedPose {
                t_us: 0,
                pose: [0.0, 0.0, 0.0, 0.0, 0.0, 1e10],
            },
        };
        assert_eq!(
            bad.encode(&mut buf),
            Err(EncodeError::OutOfRange { index: 6 })
        );
        let bad = Message {
            code: 2007,
            payload: Payload::Text(String::try_from("hi").unwrap()),
        };
        assert_eq!(
            bad.encode(&mut buf),
            Err(EncodeError::PayloadMismatch { code: 2007 })
        );
        assert_eq!(
            Message::text(2007, "x"),
            Err(EncodeError::PayloadMismatch { code: 2007 })
        );
        assert_eq!(
            Message::text(1000, &"x".repeat(161)),
            Err(EncodeError::TooLong)
        );
        assert_eq!(
            Message::text(1000, "a\0"),
            Err(EncodeError::InvalidChar { index: 1 })
        );
        assert_eq!(
            Message::text(1000, "é"),
            Err(EncodeError::InvalidChar { index: 0 })
        );
        let bad = Message {
            code: 1000,
            payload: Payload::Text(String::try_from("né").unwrap()),
        };
        assert_eq!(
            bad.encode(&mut buf),
            Err(EncodeError::InvalidChar { index: 1 })
        );
        let m = text(3000, "Connected to Meca500 R3 v9.3.0");
        let mut small = [0u8; 10];
        assert_eq!(
            m.encode(&mut small),
            Err(EncodeError::BufferTooSmall { needed: 39 })
        );
        let mut exact = [0u8; 39];
        assert_eq!(m.encode(&mut exact), Ok(39));
    }
}
