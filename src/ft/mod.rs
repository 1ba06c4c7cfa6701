//! Force/torque conditioning: the [`Wrench`] type, its change of frame (Eq. 3), and gravity and
//! bias compensation of the handpiece (Vougioukas 2001).

mod wrench;

pub use wrench::Wrench;
