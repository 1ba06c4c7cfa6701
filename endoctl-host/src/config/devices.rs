//! `[devices]` → [`RobotDevice`], [`FtDevice`], [`BoardDevice`]: addresses, the drivers'
//! settings with their own rules, and every timeout that the loop waits on checked against the
//! control period (the robot's tick budget, the Net F/T read, the EtherCAT frame: each shorter
//! than the period; the robot's velocity timeout longer).

use std::time::Duration as StdDuration;

use endoctl::ft::{AtiOutputs, AtiScaling, BiasSequencer, ForceUnit, TorqueUnit};
use endoctl::host::drivers::ethercat::EthercatConfig;
use endoctl::host::drivers::meca500::{DriverConfig, MAX_TICK_BUDGET};

use super::error::{ConfigError, Problem};
use super::file::{RawBoard, RawFtDevice, RawRobot};
use super::station::{BoardDevice, FtDevice, RobotDevice};
use super::validate::At;
use super::validate::{MS, S, US};

/// Default Net F/T `read_timeout_us`: 0, never wait (socket timeouts are rounded up to the
/// kernel tick, see `NetFtUdp::connect`).
pub const DEFAULT_NETFT_READ_TIMEOUT_US: u64 = 0;

/// The station's default `monitoring_interval_s`, s: the joints' feed every millisecond, within
/// half the controller's default `max_age_joints` (4 ms). The driver's own default (10 ms) suits
/// a client that only watches; a control loop needs the fresher feed.
pub const STATION_MONITORING_INTERVAL_S: f64 = 0.001;

/// `[devices.board]`.
pub(crate) fn board(raw: &RawBoard) -> Result<BoardDevice, ConfigError> {
    let at = At("devices.board");
    match (&raw.addr, &raw.serial) {
        (Some(addr), None) => {
            if raw.baud.is_some() {
                return Err(at.err(
                    "baud",
                    Problem::Choice {
                        expected: "baud only with serial",
                    },
                ));
            }
            Ok(BoardDevice::Udp {
                addr: at.addr("addr", addr)?,
            })
        }
        (None, Some(path)) if !path.trim().is_empty() => {
            let baud = raw.baud.unwrap_or(crate::board::DEFAULT_BAUD);
            if baud == 0 {
                return Err(at.err("baud", Problem::Zero));
            }
            Ok(BoardDevice::Serial {
                path: path.trim().to_owned(),
                baud,
            })
        }
        (None, Some(_)) => Err(at.err(
            "serial",
            Problem::Choice {
                expected: "the serial port's path, e.g. /dev/ttyACM0",
            },
        )),
        (Some(_), Some(_)) | (None, None) => Err(at.err(
            "addr",
            Problem::Choice {
                expected: "either addr (UDP) or serial (a serial port), not both",
            },
        )),
    }
}

fn std_micros(us: u64) -> StdDuration {
    StdDuration::from_micros(us)
}

/// `[devices.robot]`.
pub(crate) fn robot(raw: &RawRobot, period_us: u64) -> Result<RobotDevice, ConfigError> {
    let at = At("devices.robot");
    let addr = at.addr("addr", &raw.addr)?;
    let mut d = DriverConfig::default().with_monitoring_interval_s(STATION_MONITORING_INTERVAL_S);
    if let Some(v) = raw.connect_timeout_ms {
        d.connect_timeout = std_micros(at.micros("connect_timeout_ms", v, MS)?);
    }
    if let Some(v) = raw.reply_timeout_ms {
        d.reply_timeout = std_micros(at.micros("reply_timeout_ms", v, MS)?);
    }
    if let Some(v) = raw.feed_timeout_ms {
        d.feed_timeout = std_micros(at.micros("feed_timeout_ms", v, MS)?);
    }
    if let Some(v) = raw.vel_timeout_s {
        d.vel_timeout_s = at.in_range("vel_timeout_s", v, 0.001, 1.0)?;
    }
    if let Some(v) = raw.monitoring_interval_s {
        d.monitoring_interval_s = at.in_range("monitoring_interval_s", v, 0.001, 1.0)?;
    }
    if let Some(v) = raw.tick_budget_us {
        d.tick_budget = std_micros(at.micros("tick_budget_us", v, US)?);
    }
    let budget_us = u64::try_from(d.tick_budget.as_micros()).unwrap_or(u64::MAX);
    if budget_us >= period_us {
        return Err(at.err(
            "tick_budget_us",
            Problem::NotShorterThanPeriod {
                got_us: budget_us,
                period_us,
            },
        ));
    }
    if d.tick_budget > MAX_TICK_BUDGET {
        return Err(at.err(
            "tick_budget_us",
            Problem::OutOfRange {
                got: budget_us as f64,
                min: 1.0,
                max: MAX_TICK_BUDGET.as_micros() as f64,
            },
        ));
    }
    // The robot stops by itself when no command came within its velocity timeout: it must
    // outlast one period, or the arm stops between two ticks.
    let vel_us = (d.vel_timeout_s * S).round() as u64;
    if vel_us <= period_us {
        return Err(at.err(
            "vel_timeout_s",
            Problem::NotLongerThanPeriod {
                got_us: vel_us,
                period_us,
            },
        ));
    }
    let feed_s = d.feed_timeout.as_secs_f64();
    if !(feed_s > d.monitoring_interval_s) {
        return Err(at.err(
            "feed_timeout_ms",
            Problem::Compare {
                relation: ">",
                got: feed_s * MS,
                other: "monitoring_interval_s (in ms)",
                limit: d.monitoring_interval_s * MS,
            },
        ));
    }
    d.validate()
        .map_err(|e| at.err("", Problem::Library(e.to_string())))?;
    Ok(RobotDevice { addr, driver: d })
}

fn force_unit(at: At<'_>, s: &str) -> Result<ForceUnit, ConfigError> {
    Ok(match s {
        "N" => ForceUnit::Newton,
        "lbf" => ForceUnit::PoundForce,
        "klbf" => ForceUnit::KiloPoundForce,
        "kN" => ForceUnit::KiloNewton,
        "kgf" => ForceUnit::KilogramForce,
        other => {
            return Err(at.err(
                "force_unit",
                Problem::UnknownName {
                    got: other.to_owned(),
                    known: "N, lbf, klbf, kN, kgf".into(),
                },
            ));
        }
    })
}

fn torque_unit(at: At<'_>, s: &str) -> Result<TorqueUnit, ConfigError> {
    Ok(match s {
        "N-m" => TorqueUnit::NewtonMetre,
        "N-mm" => TorqueUnit::NewtonMillimetre,
        "lbf-in" => TorqueUnit::PoundForceInch,
        "lbf-ft" => TorqueUnit::PoundForceFoot,
        "kgf-cm" => TorqueUnit::KilogramForceCentimetre,
        "kN-m" => TorqueUnit::KiloNewtonMetre,
        other => {
            return Err(at.err(
                "torque_unit",
                Problem::UnknownName {
                    got: other.to_owned(),
                    known: "N-m, N-mm, lbf-in, lbf-ft, kgf-cm, kN-m".into(),
                },
            ));
        }
    })
}

fn shorter_than_period(
    at: At<'_>,
    name: &str,
    us: u64,
    period_us: u64,
) -> Result<u64, ConfigError> {
    if us < period_us {
        Ok(us)
    } else {
        Err(at.err(
            name,
            Problem::NotShorterThanPeriod {
                got_us: us,
                period_us,
            },
        ))
    }
}

/// `[devices.ft]`.
pub(crate) fn ft(raw: &RawFtDevice, period_us: u64) -> Result<FtDevice, ConfigError> {
    let at = At("devices.ft");
    let i32_max = i64::from(i32::MAX);
    match raw {
        RawFtDevice::Netft {
            addr,
            counts_per_force,
            counts_per_torque,
            force_unit: fu,
            torque_unit: tu,
            max_counts,
            read_timeout_us,
        } => {
            let addr = at.addr("addr", addr)?;
            let default = i64::from(endoctl::ft::NETFT_DEFAULT_COUNTS);
            let cpf = at.count(
                "counts_per_force",
                counts_per_force.unwrap_or(default),
                1,
                i32_max,
            )?;
            let cpt = at.count(
                "counts_per_torque",
                counts_per_torque.unwrap_or(default),
                1,
                i32_max,
            )?;
            let scaling = AtiScaling::new(
                cpf as i32,
                cpt as i32,
                force_unit(at, fu.as_deref().unwrap_or("N"))?,
                torque_unit(at, tu.as_deref().unwrap_or("N-m"))?,
            )
            .map_err(|e| at.err("counts_per_force", Problem::Library(e.to_string())))?;
            let max_counts = match max_counts {
                Some(m) => {
                    let mut out = [0i32; 6];
                    for (i, (o, v)) in out.iter_mut().zip(&m.0).enumerate() {
                        *o = at.count(&format!("max_counts[{i}]"), *v, 1, i32_max)? as i32;
                    }
                    Some(out)
                }
                None => None,
            };
            let timeout_us = match read_timeout_us {
                // 0 is allowed here: never wait (the recommended setting).
                Some(v) if *v == 0.0 => 0,
                Some(v) => at.micros("read_timeout_us", *v, US)?,
                None => DEFAULT_NETFT_READ_TIMEOUT_US,
            };
            let timeout_us = shorter_than_period(at, "read_timeout_us", timeout_us, period_us)?;
            Ok(FtDevice::NetFt {
                addr,
                scaling,
                max_counts,
                read_timeout: std_micros(timeout_us),
            })
        }
        RawFtDevice::Ethercat {
            interface,
            calibration,
            bias_cycles,
            pdu_timeout_us,
            state_timeout_ms,
            sdo_timeout_ms,
            eeprom_timeout_ms,
            check_full_scale,
        } => {
            if interface.trim().is_empty() || interface.chars().any(char::is_whitespace) {
                return Err(at.err(
                    "interface",
                    Problem::Address {
                        got: interface.clone(),
                        reason: "must be a network interface name, e.g. eth0",
                    },
                ));
            }
            let mut c = EthercatConfig::new();
            if let Some(n) = calibration {
                c.calibration = at.count("calibration", *n, 0, 15)? as u8;
            }
            if let Some(n) = bias_cycles {
                c.bias_cycles = at.count("bias_cycles", *n, 1, i64::from(u16::MAX))? as u16;
            }
            if let Some(v) = pdu_timeout_us {
                c.pdu_timeout = std_micros(at.micros("pdu_timeout_us", *v, US)?);
            }
            let pdu_us = u64::try_from(c.pdu_timeout.as_micros()).unwrap_or(u64::MAX);
            shorter_than_period(at, "pdu_timeout_us", pdu_us, period_us)?;
            if let Some(v) = state_timeout_ms {
                c.state_timeout = std_micros(at.micros("state_timeout_ms", *v, MS)?);
            }
            if let Some(v) = sdo_timeout_ms {
                c.sdo_timeout = std_micros(at.micros("sdo_timeout_ms", *v, MS)?);
            }
            if let Some(v) = eeprom_timeout_ms {
                c.eeprom_timeout = std_micros(at.micros("eeprom_timeout_ms", *v, MS)?);
            }
            if let Some(b) = check_full_scale {
                c.check_full_scale = *b;
            }
            // The driver's own checks, so that opening it cannot refuse what was accepted here.
            AtiOutputs::new(c.calibration)
                .map_err(|e| at.err("calibration", Problem::Library(e.to_string())))?;
            BiasSequencer::new(c.bias_cycles)
                .map_err(|e| at.err("bias_cycles", Problem::Library(e.to_string())))?;
            Ok(FtDevice::Ethercat {
                interface: interface.clone(),
                config: c,
            })
        }
    }
}
