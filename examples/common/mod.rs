//! What the host examples share: [`round`] for JSON numbers rounded the way the examples always
//! printed them, and [`plot`], the plotters set-up of every figure.
//!
//! Included with `mod common;` from each example; an example uses only a part of it.
#![allow(dead_code)]

pub mod plot;

/// `x` rounded to `decimals` places exactly as `format!("{x:.decimals$}")` prints it (the same
/// round-half-to-even on the binary value), so that a serialized number parses to the value the
/// examples printed before they used serde.
pub fn round(x: f64, decimals: usize) -> f64 {
    format!("{x:.decimals$}").parse().unwrap_or(x)
}

/// `x` rounded to `digits` significant decimals after the first, as `format!("{x:.digits$e}")`
/// prints it.
pub fn round_e(x: f64, digits: usize) -> f64 {
    format!("{x:.digits$e}").parse().unwrap_or(x)
}

/// [`round`] over an array.
pub fn round_all<const N: usize>(xs: [f64; N], decimals: usize) -> [f64; N] {
    xs.map(|x| round(x, decimals))
}

/// The `--ptm` option of the procedure examples: `exact`, `nominal` or `calibrated`
/// ([`PtmSetup`](endoctl::host::sim::surgery::PtmSetup)).
pub fn parse_ptm(s: &str) -> Result<endoctl::host::sim::surgery::PtmSetup, String> {
    endoctl::host::sim::surgery::PtmSetup::parse(s)
        .ok_or_else(|| format!("{s:?}: expected exact, nominal or calibrated"))
}

/// The `--variant` option of the procedure examples: a controller variant's label `a`–`d`
/// ([`Variant::from_label`](endoctl::control::Variant::from_label)).
pub fn parse_variant(s: &str) -> Result<char, String> {
    let mut chars = s.chars();
    match (chars.next(), chars.next()) {
        (Some(c), None) if endoctl::control::Variant::from_label(c).is_some() => Ok(c),
        _ => Err(format!("not a variant (a, b, c, d): {s}")),
    }
}
