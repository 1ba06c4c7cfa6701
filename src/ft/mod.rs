//! Force/torque conditioning: the [`Wrench`] type, its change of frame (Eq. 3), and gravity and
//! bias compensation of the handpiece (Vougioukas 2001).

mod gravity;
mod wrench;

pub use gravity::{
    DEFAULT_MAX_COM_MM, DEFAULT_MIN_EXCITATION, GravityConfig, GravityError, GravityIdentification,
    GravityModel, MIN_POSES, STANDARD_GRAVITY,
};
pub use wrench::Wrench;
