//! Incremental framing of a byte stream in any chunking, and the two parsers built on it.

use heapless::Vec;

use super::{Command, MAX_FRAME, Message, ParseError};

/// Splits a byte stream into NUL-terminated frames (optionally also `\n`-terminated), whatever
/// the chunking of the input.
///
/// Frames are at most `N` bytes (terminator excluded). A frame that grows past `N` is reported
/// once as [`ParseError::Oversized`] as soon as the overflow is seen, then its bytes are dropped
/// up to the next terminator, after which framing resumes: a good frame after a terminator is
/// never lost. Empty frames (two terminators in a row, mecademicpy's lone NUL after connecting)
/// are skipped. Work is O(bytes pushed); a frame that arrives whole within one `push` is handed
/// out without copying.
#[derive(Clone, Debug)]
pub struct FrameBuffer<const N: usize = MAX_FRAME> {
    buf: Vec<u8, N>,
    newline: bool,
    discarding: bool,
}

impl<const N: usize> Default for FrameBuffer<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> FrameBuffer<N> {
    /// An empty buffer splitting at NUL only (the robot → client direction).
    ///
    /// ```
    /// use endoctl::meca500::protocol::FrameBuffer;
    /// let mut fb: FrameBuffer = FrameBuffer::new();
    /// let mut n = 0;
    /// fb.push(b"[2230][1]\0[22", |f| { assert_eq!(f, Ok(&b"[2230][1]"[..])); n += 1 });
    /// assert_eq!(n, 1);
    /// ```
    pub fn new() -> Self {
        Self {
            buf: Vec::new(),
            newline: false,
            discarding: false,
        }
    }

    /// Also treat `\n` as a terminator (the client → robot direction: docs/meca500.md accepts it).
    ///
    /// ```
    /// use endoctl::meca500::protocol::FrameBuffer;
    /// let mut fb = FrameBuffer::<64>::new().accept_newline(true);
    /// let mut frames = 0;
    /// fb.push(b"Home\nGetPose\0", |f| { assert!(f.is_ok()); frames += 1 });
    /// assert_eq!(frames, 2);
    /// ```
    pub fn accept_newline(mut self, on: bool) -> Self {
        self.newline = on;
        self
    }

    /// Bytes of an unfinished frame held so far (0 while dropping an oversized frame).
    ///
    /// ```
    /// use endoctl::meca500::protocol::FrameBuffer;
    /// let mut fb: FrameBuffer = FrameBuffer::new();
    /// fb.push(b"[22", |_| {});
    /// assert_eq!(fb.pending(), 3);
    /// ```
    pub fn pending(&self) -> usize {
        self.buf.len()
    }

    /// `true` while the rest of an oversized frame is being dropped.
    ///
    /// ```
    /// use endoctl::meca500::protocol::FrameBuffer;
    /// let mut fb = FrameBuffer::<4>::new();
    /// fb.push(b"123456", |_| {});
    /// assert!(fb.is_discarding());
    /// fb.push(b"\0", |_| {});
    /// assert!(!fb.is_discarding());
    /// ```
    pub fn is_discarding(&self) -> bool {
        self.discarding
    }

    /// Forgets any partial frame (for example after a reconnect).
    ///
    /// ```
    /// use endoctl::meca500::protocol::FrameBuffer;
    /// let mut fb: FrameBuffer = FrameBuffer::new();
    /// fb.push(b"[22", |_| {});
    /// fb.clear();
    /// assert_eq!(fb.pending(), 0);
    /// ```
    pub fn clear(&mut self) {
        self.buf.clear();
        self.discarding = false;
    }

    /// Feeds `bytes`; calls `on_frame` once per complete non-empty frame (terminator excluded)
    /// and once per oversized frame, in stream order.
    ///
    /// ```
    /// use endoctl::meca500::protocol::{FrameBuffer, ParseError};
    /// let mut fb = FrameBuffer::<8>::new();
    /// let mut out = Vec::new();
    /// fb.push(b"0123456789ab\0ok\0", |f| out.push(f.map(|b| b.to_vec())));
    /// assert_eq!(out, [Err(ParseError::Oversized { len: 12 }), Ok(b"ok".to_vec())]);
    /// ```
    pub fn push(&mut self, bytes: &[u8], mut on_frame: impl FnMut(Result<&[u8], ParseError>)) {
        let newline = self.newline;
        let mut rest = bytes;
        loop {
            let end = rest.iter().position(|&b| b == 0 || (newline && b == b'\n'));
            let Some(end) = end else {
                self.take_partial(rest, &mut on_frame);
                return;
            };
            let (seg, tail) = rest.split_at(end);
            rest = tail.get(1..).unwrap_or(&[]);
            if self.discarding {
                self.discarding = false;
            } else if self.buf.is_empty() {
                if seg.len() > N {
                    on_frame(Err(ParseError::Oversized { len: seg.len() }));
                } else if !seg.is_empty() {
                    on_frame(Ok(seg));
                }
            } else if self.buf.extend_from_slice(seg).is_ok() {
                on_frame(Ok(&self.buf));
            } else {
                on_frame(Err(ParseError::Oversized {
                    len: self.buf.len().saturating_add(seg.len()),
                }));
            }
            self.buf.clear();
        }
    }

    /// Keeps an unterminated tail, or reports the overflow and starts dropping.
    fn take_partial(&mut self, tail: &[u8], on_frame: &mut impl FnMut(Result<&[u8], ParseError>)) {
        if self.discarding || tail.is_empty() {
            return;
        }
        if self.buf.extend_from_slice(tail).is_err() {
            on_frame(Err(ParseError::Oversized {
                len: self.buf.len().saturating_add(tail.len()),
            }));
            self.buf.clear();
            self.discarding = true;
        }
    }
}

/// Robot → client: frames a byte stream and parses each frame with [`Message::parse`].
#[derive(Clone, Debug, Default)]
pub struct MessageParser<const N: usize = MAX_FRAME> {
    frames: FrameBuffer<N>,
}

impl<const N: usize> MessageParser<N> {
    /// An empty parser (NUL-terminated frames of at most `N` bytes).
    ///
    /// ```
    /// use endoctl::meca500::protocol::{MessageParser, Payload};
    /// let mut p: MessageParser = MessageParser::new();
    /// let mut stamps = Vec::new();
    /// for chunk in [&b"[2230][15"[..], b"000]\0[2230][30000]\0"] {
    ///     p.push(chunk, |m| if let Ok(m) = m { stamps.push(m.payload) });
    /// }
    /// assert_eq!(stamps, [Payload::Timestamp(15_000), Payload::Timestamp(30_000)]);
    /// ```
    pub fn new() -> Self {
        Self {
            frames: FrameBuffer::new(),
        }
    }

    /// Feeds `bytes`; calls `on_message` once per complete frame: the message, or why the
    /// frame was refused. Empty and whitespace-only frames are skipped.
    ///
    /// ```
    /// use endoctl::meca500::protocol::{MessageParser, ParseError};
    /// let mut p: MessageParser = MessageParser::new();
    /// let mut out = Vec::new();
    /// p.push(b"[2007][1,1]\0[3000][Connected to Meca500 R3 v9.3.0]\0", |m| out.push(m.map(|m| m.code)));
    /// assert_eq!(out, [Err(ParseError::FieldCount { code: 2007, expected: 7, found: 2 }), Ok(3000)]);
    /// ```
    pub fn push(&mut self, bytes: &[u8], mut on_message: impl FnMut(Result<Message, ParseError>)) {
        self.frames
            .push(bytes, |frame| match frame.and_then(Message::parse) {
                Err(ParseError::Empty) => {}
                r => on_message(r),
            });
    }

    /// Forgets any partial frame (for example after a reconnect).
    ///
    /// ```
    /// use endoctl::meca500::protocol::MessageParser;
    /// let mut p: MessageParser = MessageParser::new();
    /// p.push(b"[22", |_| {});
    /// p.clear();
    /// ```
    pub fn clear(&mut self) {
        self.frames.clear();
    }
}

/// Client → robot (the simulator side): frames at NUL or `\n`, skips empty frames (the lone
/// NUL mecademicpy sends after connecting, `\r\n` line ends) and parses each with
/// [`Command::parse`].
#[derive(Clone, Debug)]
pub struct CommandParser<const N: usize = MAX_FRAME> {
    frames: FrameBuffer<N>,
}

impl<const N: usize> Default for CommandParser<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> CommandParser<N> {
    /// An empty parser (frames of at most `N` bytes).
    ///
    /// ```
    /// use endoctl::meca500::protocol::{Command, CommandParser};
    /// let mut p: CommandParser = CommandParser::new();
    /// let mut out = Vec::new();
    /// p.push(b"\0-GetRobotSerial\0Home\r\n", |c| out.push(c));
    /// assert_eq!(out, [Ok(Command::GetRobotSerial), Ok(Command::Home)]);
    /// ```
    pub fn new() -> Self {
        Self {
            frames: FrameBuffer::new().accept_newline(true),
        }
    }

    /// Feeds `bytes`; calls `on_command` once per complete non-blank frame.
    ///
    /// ```
    /// use endoctl::meca500::protocol::{CommandParser, ParseError};
    /// let mut p: CommandParser = CommandParser::new();
    /// let mut out = Vec::new();
    /// p.push(b"MoveJointsVel(1,2)\0", |c| out.push(c));
    /// assert_eq!(out, [Err(ParseError::ArgCount { expected: 6, found: 2 })]);
    /// ```
    pub fn push(&mut self, bytes: &[u8], mut on_command: impl FnMut(Result<Command, ParseError>)) {
        self.frames
            .push(bytes, |frame| match frame.and_then(Command::parse) {
                Err(ParseError::Empty) => {}
                r => on_command(r),
            });
    }

    /// Forgets any partial frame (for example after a reconnect).
    ///
    /// ```
    /// use endoctl::meca500::protocol::CommandParser;
    /// let mut p: CommandParser = CommandParser::new();
    /// p.push(b"Ho", |_| {});
    /// p.clear();
    /// ```
    pub fn clear(&mut self) {
        self.frames.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meca500::protocol::Payload;

    fn frames<const N: usize>(
        fb: &mut FrameBuffer<N>,
        chunks: &[&[u8]],
    ) -> std::vec::Vec<Result<std::vec::Vec<u8>, ParseError>> {
        let mut out = std::vec::Vec::new();
        for c in chunks {
            fb.push(c, |f| out.push(f.map(<[u8]>::to_vec)));
        }
        out
    }

    const FEED: &[u8] = b"[3000][Connected to Meca500 R3 v9.3.0]\0[2007][1,1,0,0,0,1,1]\0\
[2200][15000,10,0,15,0,-20,-50]\0[2201][15000,190,0,308,0,90,0]\0[2230][15000]\0";

    fn parse_all(chunks: &[&[u8]]) -> std::vec::Vec<Result<Message, ParseError>> {
        let mut p: MessageParser = MessageParser::new();
        let mut out = std::vec::Vec::new();
        for c in chunks {
            p.push(c, |m| out.push(m));
        }
        out
    }

    #[test]
    fn every_split_of_every_frame() {
        let whole = parse_all(&[FEED]);
        assert_eq!(whole.len(), 5);
        assert!(whole.iter().all(Result::is_ok));
        for k in 0..=FEED.len() {
            let (a, b) = FEED.split_at(k);
            assert_eq!(parse_all(&[a, b]), whole, "split at {k}");
        }
        let bytes: std::vec::Vec<&[u8]> = FEED.chunks(1).collect();
        assert_eq!(parse_all(&bytes), whole);
        for k in 0..FEED.len() {
            for j in k..=FEED.len() {
                assert_eq!(parse_all(&[&FEED[..k], &FEED[k..j], &FEED[j..]]), whole);
            }
        }
    }

    #[test]
    fn empty_frames_are_skipped() {
        let mut fb = FrameBuffer::<16>::new();
        assert_eq!(
            frames(&mut fb, &[b"\0\0a\0\0", b"\0b", b"\0"]),
            [Ok(b"a".to_vec()), Ok(b"b".to_vec())]
        );
    }

    #[test]
    fn oversized_then_resync() {
        // Whole in one chunk, across chunks, and exactly at capacity.
        let mut fb = FrameBuffer::<4>::new();
        assert_eq!(
            frames(&mut fb, &[b"12345\0ok\0"]),
            [Err(ParseError::Oversized { len: 5 }), Ok(b"ok".to_vec())]
        );
        assert_eq!(
            frames(&mut fb, &[b"12", b"3", b"45", b"67", b"8\0o", b"k\0"]),
            [Err(ParseError::Oversized { len: 5 }), Ok(b"ok".to_vec())]
        );
        assert!(!fb.is_discarding());
        assert_eq!(
            frames(&mut fb, &[b"12", b"34", b"\0"]),
            [Ok(b"1234".to_vec())]
        );
        assert_eq!(
            frames(&mut fb, &[b"12", b"345\0"]),
            [Err(ParseError::Oversized { len: 5 })]
        );
        assert_eq!(fb.pending(), 0);
    }

    #[test]
    fn garbage_then_good_message() {
        let mut p = MessageParser::<32>::new();
        let mut out = std::vec::Vec::new();
        let garbage: std::vec::Vec<u8> = (0..200u8).map(|i| i.wrapping_mul(37) | 1).collect();
        p.push(&garbage, |m| out.push(m));
        p.push(b"\0[2230][7]\0", |m| out.push(m));
        assert!(
            out.iter()
                .any(|r| matches!(r, Err(ParseError::Oversized { .. })))
        );
        assert_eq!(
            out.last(),
            Some(&Ok(Message {
                code: 2230,
                payload: Payload::Timestamp(7)
            }))
        );
    }

    #[test]
    fn message_parser_reports_bad_frames_and_keeps_going() {
        let out = parse_all(&[b"[2007][1,1]\0junk\0[2230][5]\0[2230][x\xff]\0\r\n\0"]);
        assert_eq!(
            out,
            [
                Err(ParseError::FieldCount {
                    code: 2007,
                    expected: 7,
                    found: 2
                }),
                Err(ParseError::MissingBracket),
                Ok(Message {
                    code: 2230,
                    payload: Payload::Timestamp(5)
                }),
                Err(ParseError::NonAscii { index: 8 }),
            ]
        );
    }

    #[test]
    fn command_parser_connect_sequence() {
        let stream: &[u8] = b"\0-GetRobotSerial\0-GetFwVersionFull\0-GetRealTimeMonitoring\0\
-GetMonitoringInterval\0-SetRtc(1712345678)\0-SetCtrlPortMonitoring(1)\0ActivateRobot\0Home\0\
MoveJointsVel(10,0,0,0,0,-20)\0SetCheckpoint(1)\0-SyncCmdQueue(2)\0GetRtJointPos\n\r\n";
        let expected = [
            Command::GetRobotSerial,
            Command::GetFwVersionFull,
            Command::GetRealTimeMonitoring,
            Command::GetMonitoringInterval,
            Command::SetRtc(1712345678),
            Command::SetCtrlPortMonitoring(true),
            Command::ActivateRobot,
            Command::Home,
            Command::MoveJointsVel([10.0, 0.0, 0.0, 0.0, 0.0, -20.0]),
            Command::SetCheckpoint(1),
            Command::SyncCmdQueue(2),
            Command::GetRtJointPos,
        ];
        for k in 0..=stream.len() {
            let mut p: CommandParser = CommandParser::new();
            let mut out = std::vec::Vec::new();
            let (a, b) = stream.split_at(k);
            p.push(a, |c| out.push(c.unwrap()));
            p.push(b, |c| out.push(c.unwrap()));
            assert_eq!(out, expected, "split at {k}");
        }
    }

    #[test]
    fn command_parser_oversized_resync() {
        let mut p = CommandParser::<16>::new();
        let mut out = std::vec::Vec::new();
        p.push(b"MoveJointsVel(1,2,3", |c| out.push(c));
        p.push(b",4,5,6)\nHome\n", |c| out.push(c));
        assert_eq!(
            out,
            [Err(ParseError::Oversized { len: 19 }), Ok(Command::Home)]
        );
    }
}
