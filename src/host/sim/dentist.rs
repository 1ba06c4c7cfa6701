//! The scripted dentist (std only): a small state machine that guides the handpiece, presses
//! the station's buttons and exchanges the files, seeing only the time, the workflow state on
//! the screen and where the file is ([`Contact`], ᴾT_F).
//!
//! # Script ([`Phase`])
//! 1. [`Guide`](Phase::Guide): the hand pulls the file toward the canal entrance
//!    ([`hand_wrench`], withdrawal 0); when the tip has been within 0.15 mm of the entrance and
//!    1° of the canal axis for 0.3 s, the dentist sends PtmConnected, Register and Start on
//!    three consecutive ticks and lets go.
//! 2. [`Starting`](Phase::Starting): waiting for the answer to Start. The state seen becomes
//!    automated → [`Auto`](Phase::Auto) (the file starts: [`Outcome::started`]); otherwise the
//!    Start was refused (logged as F13) and the dentist guides again. When the loop is
//!    synchronous ([`DentistConfig::answer_timeout_s`] `None`: the state is observed after the
//!    controller has handled the tick's event, as in [`Surgery`](super::surgery::Surgery)) the
//!    answer is the state of the same tick and must be Insertion. When it is asynchronous
//!    (`Some(w)`: the events travel through a channel and the state comes back through the
//!    station's status a few ticks later), the Start is taken as refused only when no
//!    automated state has been seen `w` seconds after it was sent.
//! 3. [`Auto`](Phase::Auto): hands off. The first Idle after an automated state ends the file:
//!    [`Exchange`](Phase::Exchange) if another file follows, otherwise
//!    [`Ending`](Phase::Ending). Troubleshooting or Halted → Ending.
//! 4. [`Exchange`](Phase::Exchange): the hand holds the file 3 mm out of the canal for
//!    `exchange_s`, then the dentist sends FileExchange { resume: true } (on the next tick's
//!    [`event`](Dentist::event)), puts the next file in ([`Outcome::next_file`]) and guides
//!    again.
//! 5. [`Ending`](Phase::Ending) for one second (to show the stop), then [`Done`](Phase::Done).
//!    Troubleshooting or Halted while guiding or exchanging also ends the script.
//!
//! # One tick
//! [`Dentist::hand`] (the wrench on the file, for the F/T sensor) and [`Dentist::event`] (the
//! button pressed, if any) before the controller; [`Dentist::observe`] with the state shown
//! after it. The dentist remembers the state it saw last (Idle at first) to detect a change.

use nalgebra::{Isometry3, Vector3};

use super::FILE_TIP_MM;
use super::canal::Contact;
use crate::ft::Wrench;
use crate::workflow::{Event, State};

/// The dentist's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DentistConfig {
    /// Number of files to use.
    pub files: usize,
    /// Time the dentist takes for a file exchange, s.
    pub exchange_s: f64,
    /// `None`: the state observed after a tick answers that tick's event (a synchronous loop).
    /// `Some(w)`: the state lags the events; a Start is taken as refused only when no
    /// automated state has been seen `w` s after it (module docs). A few hundred ms.
    pub answer_timeout_s: Option<f64>,
}

impl DentistConfig {
    /// A synchronous dentist for `files` files taking `exchange_s` per exchange.
    pub fn new(files: usize, exchange_s: f64) -> Self {
        Self {
            files,
            exchange_s,
            answer_timeout_s: None,
        }
    }
}

/// Where the dentist is in the script (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// The hand guides the file to the entrance.
    Guide {
        /// Since when the file has been aligned, s.
        aligned_since: Option<f64>,
        /// Events of the PtmConnected, Register, Start sequence sent so far.
        sent: u8,
    },
    /// Start sent at `sent_s`; waiting for the automated state.
    Starting {
        /// When Start was sent, s.
        sent_s: f64,
    },
    /// The controller runs the procedure.
    Auto,
    /// Holding the handpiece out of the canal until the time, s.
    Exchange {
        /// End of the exchange, s.
        until_s: f64,
    },
    /// Finished; runs on until the time, s, to show the stop.
    Ending {
        /// End of the run, s.
        until_s: f64,
    },
    /// Done.
    Done,
}

/// What an observation changed ([`Dentist::observe`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outcome {
    /// The current file's automated procedure started (the Start was answered).
    pub started: bool,
    /// The dentist put file `i` in the handpiece (after an exchange).
    pub next_file: Option<usize>,
}

/// The scripted dentist (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Dentist {
    config: DentistConfig,
    phase: Phase,
    pending: Option<Event>,
    file: usize,
    seen: State,
}

impl Dentist {
    /// A dentist guiding the first file, having seen Idle.
    ///
    /// ```
    /// use endoctl::host::sim::dentist::{Dentist, DentistConfig, Phase};
    /// let d = Dentist::new(DentistConfig::new(3, 10.0));
    /// assert_eq!(d.phase(), Phase::Guide { aligned_since: None, sent: 0 });
    /// ```
    pub fn new(config: DentistConfig) -> Self {
        Self {
            config,
            phase: Phase::Guide {
                aligned_since: None,
                sent: 0,
            },
            pending: None,
            file: 0,
            seen: State::Idle,
        }
    }

    /// The hand's wrench on the file for the file at `file_in_canal` (ᴾT_F): guiding to the
    /// entrance, holding 3 mm out during an exchange, nothing otherwise.
    pub fn hand(&self, file_in_canal: &Isometry3<f64>) -> Wrench<f64> {
        match self.phase {
            Phase::Guide { .. } => hand_wrench(file_in_canal, 0.0),
            Phase::Exchange { .. } => hand_wrench(file_in_canal, 3.0),
            _ => Wrench::zero(),
        }
    }

    /// The event the dentist sends at `t_s`, seeing the contact and ᴾT_F: an event to resend
    /// first, else the PtmConnected, Register, Start sequence once the file has been aligned for
    /// 0.3 s.
    pub fn event(
        &mut self,
        t_s: f64,
        contact: &Contact,
        file_in_canal: &Isometry3<f64>,
    ) -> Option<Event> {
        if let Some(e) = self.pending.take() {
            return Some(e);
        }
        let Phase::Guide {
            aligned_since,
            sent,
        } = self.phase
        else {
            return None;
        };
        let tilt = (file_in_canal.rotation * Vector3::z())
            .z
            .clamp(-1.0, 1.0)
            .acos();
        let aligned = contact.orifice_offset_mm < 0.15
            && tilt < 1f64.to_radians()
            && contact.tip_depth_mm.abs() < 0.15;
        let since = match (aligned, aligned_since) {
            (true, Some(s)) => Some(s),
            (true, None) => Some(t_s),
            (false, _) => None,
        };
        let mut event = None;
        let mut sent_now = sent;
        if let Some(s) = since
            && t_s - s >= 0.3
        {
            event = match sent {
                0 => Some(Event::PtmConnected),
                1 => Some(Event::Register),
                2 => Some(Event::Start),
                _ => None,
            };
            sent_now = sent.saturating_add(1);
        }
        self.phase = if sent_now >= 3 {
            Phase::Starting { sent_s: t_s }
        } else {
            Phase::Guide {
                aligned_since: since,
                sent: sent_now,
            }
        };
        event
    }

    /// The event this tick sent was lost (a late loop did not read it): it is sent again on
    /// the next [`event`](Self::event).
    pub fn resend(&mut self, event: Event) {
        self.pending = Some(event);
    }

    /// The dentist sees `state` on the screen at `t_s` (after the tick's events, module docs).
    pub fn observe(&mut self, t_s: f64, state: State) -> Outcome {
        let previous = self.seen;
        self.seen = state;
        let mut out = Outcome::default();
        match self.phase {
            Phase::Starting { sent_s } => {
                let answered = match self.config.answer_timeout_s {
                    None => Some(state == State::Insertion),
                    Some(_) if state.is_automated() => Some(true),
                    Some(w) => (t_s - sent_s >= w).then_some(false),
                };
                match answered {
                    Some(true) => {
                        self.phase = Phase::Auto;
                        out.started = true;
                    }
                    // Start refused (logged as F13): try again.
                    Some(false) => {
                        self.phase = Phase::Guide {
                            aligned_since: None,
                            sent: 0,
                        };
                    }
                    None => {}
                }
            }
            Phase::Auto => match state {
                State::Idle if previous != State::Idle => {
                    self.phase = if self.file + 1 < self.config.files {
                        Phase::Exchange {
                            until_s: t_s + self.config.exchange_s,
                        }
                    } else {
                        Phase::Ending { until_s: t_s + 1.0 }
                    };
                }
                State::Troubleshooting | State::Halted => {
                    self.phase = Phase::Ending { until_s: t_s + 1.0 };
                }
                _ => {}
            },
            Phase::Exchange { until_s } if t_s >= until_s => {
                self.file += 1;
                self.pending = Some(Event::FileExchange { resume: true });
                self.phase = Phase::Guide {
                    aligned_since: None,
                    sent: 0,
                };
                out.next_file = Some(self.file);
            }
            Phase::Ending { until_s } if t_s >= until_s => self.phase = Phase::Done,
            _ => {}
        }
        if matches!(
            self.phase,
            Phase::Guide { .. } | Phase::Starting { .. } | Phase::Exchange { .. }
        ) && matches!(state, State::Halted | State::Troubleshooting)
        {
            self.phase = Phase::Ending { until_s: t_s + 1.0 };
        }
        out
    }

    /// Where the dentist is in the script.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The index of the file in the handpiece.
    pub fn file(&self) -> usize {
        self.file
    }

    /// Whether the script has finished its last file or seen a stop (it is ending or done).
    pub fn ending(&self) -> bool {
        matches!(self.phase, Phase::Ending { .. } | Phase::Done)
    }

    /// Whether the script is over.
    pub fn done(&self) -> bool {
        self.phase == Phase::Done
    }
}

/// The dentist's hand on the handpiece: springs pulling the file toward the canal axis with the
/// tip `withdraw_mm` above the entrance (1.5 N/mm, 100 N·mm/rad, at most 1 N and 20 N·mm), as
/// the wrench on the file in {F} about its origin, for the file at `file_in_canal` (ᴾT_F).
///
/// ```
/// use endoctl::host::sim::{FILE_TIP_MM, dentist::hand_wrench};
/// use endoctl::nalgebra::Isometry3;
/// // The tip 2 mm right of the entrance (+x of {P}): the hand pulls back along −x with 1 N.
/// let p_f = Isometry3::translation(2.0, 0.0, -FILE_TIP_MM);
/// let w = hand_wrench(&p_f, 0.0);
/// assert!((w.force.x + 1.0).abs() < 1e-12 && w.torque.norm() < 1e-12);
/// ```
pub fn hand_wrench(file_in_canal: &Isometry3<f64>, withdraw_mm: f64) -> Wrench<f64> {
    let target = Isometry3::translation(0.0, 0.0, -FILE_TIP_MM - withdraw_mm);
    let e = file_in_canal.inverse() * target;
    // A gentle hand: at most 1 N and 20 N·mm.
    let f = e.translation.vector * 1.5;
    let t = e.rotation.scaled_axis() * 100.0;
    Wrench::new(
        f * (1.0 / f.norm()).min(1.0),
        t * (20.0 / t.norm()).min(1.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.002;

    fn at_entrance() -> (Contact, Isometry3<f64>) {
        let contact = Contact {
            wrench: Wrench::zero(),
            tip_depth_mm: 0.0,
            axial_force_n: 0.0,
            lateral_force_n: 0.0,
            orifice_offset_mm: 0.0,
        };
        (contact, Isometry3::translation(0.0, 0.0, -FILE_TIP_MM))
    }

    /// Ticks from `k0` with the file aligned, the state `state(k)` observed after each; the
    /// events sent, with their tick.
    fn run(
        d: &mut Dentist,
        ticks: core::ops::Range<u32>,
        state: impl Fn(u32) -> State,
    ) -> std::vec::Vec<(u32, Event)> {
        let (c, p_f) = at_entrance();
        let mut sent = std::vec::Vec::new();
        for k in ticks {
            let t = f64::from(k) * DT;
            if let Some(e) = d.event(t, &c, &p_f) {
                sent.push((k, e));
            }
            d.observe(t, state(k));
        }
        sent
    }

    #[test]
    fn it_sends_the_three_events_in_order_after_0_3_s_aligned() {
        let mut d = Dentist::new(DentistConfig::new(2, 10.0));
        let (_, p_f) = at_entrance();
        let off = Isometry3::translation(1.0, 0.0, -FILE_TIP_MM);
        assert!(d.hand(&off).force.norm() > 0.99); // guiding
        let sent = run(&mut d, 0..200, |k| {
            if k >= 152 {
                State::Insertion
            } else {
                State::Idle
            }
        });
        // Aligned from tick 0: 0.3 s is tick 150.
        assert_eq!(
            sent,
            [
                (150, Event::PtmConnected),
                (151, Event::Register),
                (152, Event::Start)
            ]
        );
        assert_eq!(d.phase(), Phase::Auto);
        assert_eq!(d.hand(&p_f), Wrench::zero()); // let go
    }

    #[test]
    fn a_refused_start_is_retried_at_once_when_synchronous() {
        let mut d = Dentist::new(DentistConfig::new(1, 10.0));
        let sent = run(&mut d, 0..153, |_| State::Idle);
        assert_eq!(sent.last(), Some(&(152, Event::Start)));
        assert_eq!(
            d.phase(),
            Phase::Guide {
                aligned_since: None,
                sent: 0
            }
        );
    }

    #[test]
    fn asynchronous_it_waits_for_the_answer_before_retrying_start() {
        let mut config = DentistConfig::new(1, 10.0);
        config.answer_timeout_s = Some(0.3);
        let mut d = Dentist::new(config);
        let sent = run(&mut d, 0..153, |_| State::Idle);
        assert_eq!(sent.last(), Some(&(152, Event::Start)));
        // The state seen lags: Idle for 100 ms more, no resend, hands off.
        let (_, p_f) = at_entrance();
        assert!(run(&mut d, 153..203, |_| State::Idle).is_empty());
        assert_eq!(d.phase(), Phase::Starting { sent_s: 152.0 * DT });
        assert_eq!(d.hand(&p_f), Wrench::zero());
        // Then the answer arrives, past Insertion already.
        let mut twin = d.clone();
        assert!(twin.observe(203.0 * DT, State::CleaningShaping).started);
        assert_eq!(twin.phase(), Phase::Auto);
        // Without an answer for 0.3 s the Start counts as refused: guide and send again.
        let sent = run(&mut d, 203..500, |_| State::Idle);
        assert_eq!(
            sent.first().map(|(_, e)| *e),
            Some(Event::PtmConnected),
            "{sent:?}"
        );
        let refused_at = 152 + 150; // 0.3 s after the Start
        assert!(sent.first().is_some_and(|(k, _)| *k > refused_at + 150));
    }

    #[test]
    fn after_idle_it_waits_exchange_s_then_asks_for_the_next_file() {
        let mut d = Dentist::new(DentistConfig::new(2, 1.0));
        run(&mut d, 0..153, |k| {
            if k == 152 {
                State::Insertion
            } else {
                State::Idle
            }
        });
        assert_eq!(d.phase(), Phase::Auto);
        let (c, p_f) = at_entrance();
        assert_eq!(d.observe(0.5, State::CleaningShaping), Outcome::default());
        assert_eq!(d.observe(0.6, State::Disengage), Outcome::default());
        assert_eq!(d.observe(0.7, State::Idle), Outcome::default());
        assert_eq!(d.phase(), Phase::Exchange { until_s: 1.7 });
        // Holding the tip 3 mm above the entrance: the hand pulls the file out (−z of {F}).
        assert!(d.hand(&p_f).force.z < -0.99);
        assert_eq!(d.event(1.0, &c, &p_f), None);
        assert_eq!(d.observe(1.69, State::Idle), Outcome::default());
        let o = d.observe(1.7, State::Idle);
        assert_eq!(o.next_file, Some(1));
        assert_eq!(d.file(), 1);
        assert_eq!(
            d.event(1.702, &c, &p_f),
            Some(Event::FileExchange { resume: true })
        );
        assert!(matches!(d.phase(), Phase::Guide { .. }));
    }

    #[test]
    fn after_the_last_file_or_a_halt_it_ends_one_second_later() {
        let mut d = Dentist::new(DentistConfig::new(1, 10.0));
        run(&mut d, 0..153, |k| {
            if k == 152 {
                State::Insertion
            } else {
                State::Idle
            }
        });
        d.observe(0.5, State::Idle);
        assert_eq!(d.phase(), Phase::Ending { until_s: 1.5 });
        assert!(d.ending() && !d.done());
        d.observe(1.5, State::Idle);
        assert!(d.done());

        let mut d = Dentist::new(DentistConfig::new(3, 10.0));
        run(&mut d, 0..153, |k| {
            if k == 152 {
                State::Insertion
            } else {
                State::Idle
            }
        });
        d.observe(0.5, State::Halted);
        assert_eq!(d.phase(), Phase::Ending { until_s: 1.5 });
        // While guiding, too.
        let mut d = Dentist::new(DentistConfig::new(3, 10.0));
        d.observe(0.0, State::Troubleshooting);
        assert!(d.ending());
    }

    #[test]
    fn a_lost_event_is_sent_again() {
        let mut d = Dentist::new(DentistConfig::new(1, 10.0));
        let (c, p_f) = at_entrance();
        d.resend(Event::Register);
        assert_eq!(d.event(0.0, &c, &p_f), Some(Event::Register));
        assert_eq!(d.event(0.002, &c, &p_f), None);
    }
}
