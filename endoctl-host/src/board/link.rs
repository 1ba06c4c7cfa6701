//! The host end of the board protocol without I/O: judges each received datagram (format, CRC,
//! freshness of the sequence, fault bits), counts what it saw, and numbers the commands.

use endoctl::board::{BoardCommand, BoardError, BoardSample, BoardStatus, COMMAND_LEN};
use endoctl::ft::SampleSequence;
use endoctl::workflow::Handpiece;
use endoctl::{Instant, Sample};

use super::stats::BoardStats;

/// What one received datagram turned out to be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Received {
    /// A fresh sample with healthy lengths (mm, s1 first), stamped at receipt.
    Sample(Sample<[f64; 6]>),
    /// A fresh sample whose status invalidates the lengths (F2).
    Fault(BoardStatus),
    /// A valid datagram whose sequence did not advance (F1).
    Stale,
    /// A datagram that does not decode.
    Invalid(BoardError),
}

/// The host end's state: the sample sequence, the next command number, the counters.
#[derive(Clone, Copy, Debug, Default)]
pub struct BoardLink {
    sequence: SampleSequence,
    next_command: u32,
    last_sample: Option<BoardSample>,
    last_command: Option<(Instant, BoardCommand)>,
    stats: BoardStats,
}

impl BoardLink {
    /// A link that has received nothing and sent nothing (the first command is number 0).
    ///
    /// ```
    /// let link = endoctl_host::board::BoardLink::new();
    /// assert_eq!(link.stats().received, 0);
    /// ```
    pub fn new() -> Self {
        Self::default()
    }

    /// Judges one datagram received at `now` (on the controller's clock): decode (a CRC error
    /// and the other format errors counted apart), then the sequence (a repeat or a step back
    /// is stale; a jump counts the samples missed), then the status.
    ///
    /// ```
    /// use endoctl::board::{BoardSample, BoardStatus};
    /// use endoctl::Instant;
    /// use endoctl_host::board::{BoardLink, Received};
    /// let mut link = BoardLink::new();
    /// let s = BoardSample::from_lengths_mm(1, 0, &[90.0f64; 6], BoardStatus::OK)?;
    /// assert!(matches!(link.on_datagram(Instant::ZERO, &s.encode()), Received::Sample(_)));
    /// assert_eq!(link.on_datagram(Instant::ZERO, &s.encode()), Received::Stale);
    /// # Ok::<(), endoctl::board::BoardError>(())
    /// ```
    pub fn on_datagram(&mut self, now: Instant, bytes: &[u8]) -> Received {
        self.stats.received += 1;
        let sample = match BoardSample::decode(bytes) {
            Ok(s) => s,
            Err(e) => {
                if matches!(e, BoardError::Crc { .. }) {
                    self.stats.crc_errors += 1;
                } else {
                    self.stats.format_errors += 1;
                }
                return Received::Invalid(e);
            }
        };
        match self.sequence.observe(sample.sequence) {
            Ok(advance) => {
                let missed = advance.map_or(0, |n| n.saturating_sub(1));
                self.stats.sequence_gaps += u64::from(missed);
            }
            Err(_) => {
                self.stats.stale += 1;
                return Received::Stale;
            }
        }
        self.last_sample = Some(sample);
        if sample.status.length_fault() {
            self.stats.faults += 1;
            return Received::Fault(sample.status);
        }
        self.stats.samples += 1;
        Received::Sample(Sample {
            value: sample.lengths_mm(),
            at: now,
        })
    }

    /// Folds one datagram into `newest`, the verdict of a drain so far: the newest fresh sample
    /// wins, so a fresh faulted sample clears an older valid one (the board's latest word is that
    /// the lengths are bad), and stale or invalid datagrams change nothing.
    ///
    /// ```
    /// use endoctl::board::{BoardSample, BoardStatus};
    /// use endoctl::Instant;
    /// use endoctl_host::board::BoardLink;
    /// let mut link = BoardLink::new();
    /// let mut newest = None;
    /// for seq in 1..=3 {
    ///     let s = BoardSample::from_lengths_mm(seq, 0, &[f64::from(seq); 6], BoardStatus::OK)?;
    ///     link.fold_newest(&mut newest, Instant::ZERO, &s.encode());
    /// }
    /// assert_eq!(newest.map(|s| s.value[0]), Some(3.0));
    /// assert_eq!(link.stats().superseded, 2);
    /// # Ok::<(), endoctl::board::BoardError>(())
    /// ```
    pub fn fold_newest(
        &mut self,
        newest: &mut Option<Sample<[f64; 6]>>,
        now: Instant,
        bytes: &[u8],
    ) {
        match self.on_datagram(now, bytes) {
            Received::Sample(s) => {
                if newest.replace(s).is_some() {
                    self.stats.superseded += 1;
                }
            }
            Received::Fault(_) => {
                if newest.take().is_some() {
                    self.stats.superseded += 1;
                }
            }
            Received::Stale | Received::Invalid(_) => {}
        }
    }

    /// Counts a frame of a byte stream (the serial link) whose framing is broken: received, and
    /// a datagram that does not decode (a format error).
    ///
    /// ```
    /// let mut link = endoctl_host::board::BoardLink::new();
    /// link.frame_failed();
    /// assert_eq!((link.stats().received, link.stats().format_errors), (1, 1));
    /// ```
    pub fn frame_failed(&mut self) {
        self.stats.received += 1;
        self.stats.format_errors += 1;
    }

    /// The next command datagram for `handpiece` at `now` (numbered, then the number advances).
    /// See [`BoardCommand::from_handpiece`]: a speed that is not a valid command turns the motor
    /// off.
    ///
    /// ```
    /// use endoctl::board::BoardCommand;
    /// use endoctl::workflow::Handpiece;
    /// use endoctl::Instant;
    /// let mut link = endoctl_host::board::BoardLink::new();
    /// let bytes = link.command(Instant::ZERO, &Handpiece::off());
    /// assert_eq!(BoardCommand::decode(&bytes), Ok(BoardCommand::off(0)));
    /// assert_eq!(link.command(Instant::ZERO, &Handpiece::off())[4], 1);
    /// ```
    pub fn command(&mut self, now: Instant, handpiece: &Handpiece<f64>) -> [u8; COMMAND_LEN] {
        let command = BoardCommand::from_handpiece(self.next_command, handpiece);
        self.next_command = self.next_command.wrapping_add(1);
        self.last_command = Some((now, command));
        command.encode()
    }

    /// Counts a command the socket took.
    pub fn sent(&mut self) {
        self.stats.commands_sent += 1;
    }

    /// Counts a command the socket refused.
    pub fn send_failed(&mut self) {
        self.stats.send_errors += 1;
    }

    /// Counts a socket error while receiving.
    pub fn recv_failed(&mut self) {
        self.stats.recv_errors += 1;
    }

    /// The counters.
    pub fn stats(&self) -> BoardStats {
        self.stats
    }

    /// The status word of the last fresh sample (valid or faulted), if any.
    pub fn last_status(&self) -> Option<BoardStatus> {
        self.last_sample.map(|s| s.status)
    }

    /// The last fresh sample as decoded (valid or faulted), with the board's time and counter,
    /// for recordings.
    pub fn last_sample(&self) -> Option<BoardSample> {
        self.last_sample
    }

    /// The last command built, with the time it was built.
    pub fn last_command(&self) -> Option<(Instant, BoardCommand)> {
        self.last_command
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use endoctl::workflow::Direction;

    fn sample(seq: u32, mm: f64, status: BoardStatus) -> [u8; 48] {
        BoardSample::from_lengths_mm(seq, u64::from(seq) * 2_000, &[mm; 6], status)
            .unwrap()
            .encode()
    }

    // F1, F2: each datagram's verdict and the counters.
    #[test]
    fn verdicts_and_counters() {
        let mut link = BoardLink::new();
        let t = Instant::from_micros(4_000);
        assert_eq!(
            link.on_datagram(t, &sample(10, 50.0, BoardStatus::OK)),
            Received::Sample(Sample {
                value: [50.0; 6],
                at: t
            })
        );
        assert_eq!(
            link.on_datagram(t, &sample(10, 51.0, BoardStatus::OK)),
            Received::Stale
        );
        assert_eq!(
            link.on_datagram(t, &sample(9, 51.0, BoardStatus::OK)),
            Received::Stale
        );
        // After the step back the tracker follows the board (a reboot): 13 is judged against 9.
        assert!(matches!(
            link.on_datagram(t, &sample(13, 52.0, BoardStatus::OK)),
            Received::Sample(_)
        ));
        let faulted = BoardStatus::OK.with_out_of_range(4);
        assert_eq!(
            link.on_datagram(t, &sample(14, 52.0, faulted)),
            Received::Fault(faulted)
        );
        assert_eq!(link.last_status(), Some(faulted));
        assert_eq!(link.last_sample().map(|s| s.board_time_us), Some(28_000));
        // The watchdog bit alone does not invalidate the lengths.
        assert!(matches!(
            link.on_datagram(
                t,
                &sample(15, 52.0, BoardStatus::OK.with_motor_watchdog(true))
            ),
            Received::Sample(_)
        ));
        let mut corrupt = sample(16, 52.0, BoardStatus::OK);
        corrupt[20] ^= 0x10;
        assert!(matches!(
            link.on_datagram(t, &corrupt),
            Received::Invalid(BoardError::Crc { .. })
        ));
        assert!(matches!(
            link.on_datagram(t, &corrupt[..47]),
            Received::Invalid(BoardError::Length { .. })
        ));
        let s = link.stats();
        assert_eq!(
            s,
            BoardStats {
                received: 8,
                samples: 3,
                superseded: 0,
                crc_errors: 1,
                format_errors: 1,
                // 10 → (9: stale, resync) → 13 is an advance of 4 from 9: 3 missed.
                sequence_gaps: 3,
                stale: 2,
                faults: 1,
                recv_errors: 0,
                commands_sent: 0,
                send_errors: 0,
            }
        );
    }

    #[test]
    fn newest_fresh_verdict_wins() {
        let mut link = BoardLink::new();
        let t = Instant::ZERO;
        let mut newest = None;
        link.fold_newest(&mut newest, t, &sample(1, 1.0, BoardStatus::OK));
        link.fold_newest(&mut newest, t, &sample(2, 2.0, BoardStatus::OK));
        // A stale and a corrupt one change nothing.
        link.fold_newest(&mut newest, t, &sample(2, 9.0, BoardStatus::OK));
        link.fold_newest(&mut newest, t, &[0u8; 48]);
        assert_eq!(newest.map(|s| s.value), Some([2.0; 6]));
        // A fresh fault clears it.
        link.fold_newest(
            &mut newest,
            t,
            &sample(3, 3.0, BoardStatus::OK.with_board_fault()),
        );
        assert_eq!(newest, None);
        link.fold_newest(&mut newest, t, &sample(4, 4.0, BoardStatus::OK));
        assert_eq!(newest.map(|s| s.value), Some([4.0; 6]));
        assert_eq!(link.stats().superseded, 2);
    }

    #[test]
    fn commands_are_numbered_and_wrap() {
        let mut link = BoardLink {
            next_command: u32::MAX,
            ..BoardLink::new()
        };
        let hp = Handpiece {
            rpm: 150.0,
            direction: Direction::Reverse,
            enabled: true,
        };
        let a = BoardCommand::decode(&link.command(Instant::from_micros(2), &hp)).unwrap();
        let b = BoardCommand::decode(&link.command(Instant::from_micros(4), &hp)).unwrap();
        assert_eq!((a.sequence, b.sequence), (u32::MAX, 0));
        assert_eq!(
            (b.rpm, b.direction, b.enabled),
            (150, Direction::Reverse, true)
        );
        assert_eq!(link.last_command(), Some((Instant::from_micros(4), b)));
    }
}
