//! The checks of single values, each naming its key: finite, positive, in a range, a whole
//! number of microseconds, a count, a device address. [`At`] is one table of the file; its
//! methods return the checked value or the [`ConfigError`] for `[table] key`.

use std::net::SocketAddr;

use super::error::{ConfigError, Problem};

/// Microseconds per unit of a `_us`, `_ms` and `_s` key.
pub(crate) const US: f64 = 1.0;
/// See [`US`].
pub(crate) const MS: f64 = 1_000.0;
/// See [`US`].
pub(crate) const S: f64 = 1_000_000.0;

/// One table of the station file (`"controller.envelope"`), the context of its keys' checks.
#[derive(Clone, Copy, Debug)]
pub(crate) struct At<'a>(pub &'a str);

impl At<'_> {
    /// The error for `name` of this table.
    pub fn err(&self, name: impl Into<String>, problem: Problem) -> ConfigError {
        ConfigError::invalid(self.0, name, problem)
    }

    /// A finite number.
    pub fn finite(&self, name: &str, v: f64) -> Result<f64, ConfigError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(name, Problem::NotFinite { got: v }))
        }
    }

    /// A finite number > 0.
    pub fn positive(&self, name: &str, v: f64) -> Result<f64, ConfigError> {
        let v = self.finite(name, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(name, Problem::NotPositive { got: v }))
        }
    }

    /// A finite number ≥ 0.
    pub fn non_negative(&self, name: &str, v: f64) -> Result<f64, ConfigError> {
        let v = self.finite(name, v)?;
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(name, Problem::Negative { got: v }))
        }
    }

    /// A finite number in `[min, max]`.
    pub fn in_range(&self, name: &str, v: f64, min: f64, max: f64) -> Result<f64, ConfigError> {
        let v = self.finite(name, v)?;
        if (min..=max).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(name, Problem::OutOfRange { got: v, min, max }))
        }
    }

    /// An integer in `[min, max]`.
    pub fn count(&self, name: &str, v: i64, min: i64, max: i64) -> Result<i64, ConfigError> {
        if (min..=max).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(
                name,
                Problem::OutOfRange {
                    got: v as f64,
                    min: min as f64,
                    max: max as f64,
                },
            ))
        }
    }

    /// Each element finite, the error naming `name[i]`.
    pub fn finite_array<const N: usize>(
        &self,
        name: &str,
        v: [f64; N],
    ) -> Result<[f64; N], ConfigError> {
        for (i, x) in v.iter().enumerate() {
            self.finite(&format!("{name}[{i}]"), *x)?;
        }
        Ok(v)
    }

    /// A duration > 0 given in a unit of `us_per_unit` microseconds (1 for `_us`, 1000 for
    /// `_ms`, 1e6 for `_s`), returned in whole microseconds.
    pub fn micros(&self, name: &str, v: f64, us_per_unit: f64) -> Result<u64, ConfigError> {
        let v = self.positive(name, v)?;
        let us = v * us_per_unit;
        let whole = us.round();
        // A decimal value of a unit (0.1 ms) is rarely exact in binary: allow a part in 1e9.
        if (us - whole).abs() > 1e-9 * us.max(1.0) || whole < 1.0 {
            return Err(self.err(name, Problem::NotWholeMicros { got_us: us }));
        }
        // One hour: beyond every timeout of the station, and far within u64.
        if whole > 3.6e9 {
            return Err(self.err(
                name,
                Problem::OutOfRange {
                    got: v,
                    min: 1.0 / us_per_unit,
                    max: 3.6e9 / us_per_unit,
                },
            ));
        }
        Ok(whole as u64)
    }

    /// A device address `ip:port`. Port 0 is accepted (a placeholder the digital twin replaces
    /// with the port it binds); the unspecified address (0.0.0.0, ::) is not a device.
    pub fn addr(&self, name: &str, s: &str) -> Result<SocketAddr, ConfigError> {
        let addr: SocketAddr = s.trim().parse().map_err(|_| {
            self.err(
                name,
                Problem::Address {
                    got: s.to_owned(),
                    reason: "must be ip:port, e.g. 192.168.0.100:10000",
                },
            )
        })?;
        if addr.ip().is_unspecified() || addr.ip().is_multicast() {
            return Err(self.err(
                name,
                Problem::Address {
                    got: s.to_owned(),
                    reason: "must be the address of one device (not unspecified or multicast)",
                },
            ));
        }
        Ok(addr)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_names_its_key_and_number() {
        let at = At("controller");
        let e = at.positive("hold_time_ms", -5.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "[controller] hold_time_ms: must be > 0 (got -5)"
        );
        assert!(at.positive("x", f64::NAN).is_err());
        assert_eq!(at.non_negative("x", 0.0).unwrap(), 0.0);
        assert!(at.non_negative("x", -0.1).is_err());
        assert!(at.in_range("x", 1.5, 0.0, 1.0).is_err());
        assert_eq!(at.count("n", 3, 1, 5).unwrap(), 3);
        assert!(at.count("n", 0, 1, 5).is_err());
        let e = at.finite_array("v", [0.0, f64::INFINITY]).unwrap_err();
        assert!(e.to_string().starts_with("[controller] v[1]:"), "{e}");
    }

    #[test]
    fn durations_are_whole_microseconds() {
        let at = At("station");
        assert_eq!(at.micros("period_ms", 2.0, 1000.0).unwrap(), 2000);
        assert_eq!(at.micros("t_s", 0.1, 1e6).unwrap(), 100_000);
        assert_eq!(at.micros("t_ms", 1.5, 1000.0).unwrap(), 1500);
        assert!(at.micros("period_us", 0.5, 1.0).is_err());
        assert!(at.micros("period_us", 0.0, 1.0).is_err());
        assert!(at.micros("period_us", 1e12, 1.0).is_err());
    }

    #[test]
    fn addresses_are_ip_and_port() {
        let at = At("devices.robot");
        assert_eq!(
            at.addr("addr", "192.168.0.100:10000").unwrap().port(),
            10000
        );
        assert_eq!(at.addr("addr", "127.0.0.1:0").unwrap().port(), 0);
        assert!(at.addr("addr", "meca500").is_err());
        assert!(at.addr("addr", "192.168.0.100").is_err());
        assert!(at.addr("addr", "0.0.0.0:10000").is_err());
        let e = at.addr("addr", "robot:1").unwrap_err();
        assert!(e.to_string().starts_with("[devices.robot] addr:"), "{e}");
    }
}
