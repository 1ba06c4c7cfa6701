//! The command token: 128 random bits, printed by the host at start.

use super::MonitorError;

/// The command token (32 hex digits).
#[derive(Clone, PartialEq, Eq)]
pub struct Token(String);

impl core::fmt::Debug for Token {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("Token(..)")
    }
}

impl Token {
    /// A fresh token from the operating system's random source.
    ///
    /// ```
    /// use endoctl_host::monitor::Token;
    /// let (a, b) = (Token::random()?, Token::random()?);
    /// assert_eq!(a.as_str().len(), 32);
    /// assert_ne!(a, b);
    /// assert!(a.matches(a.as_str()) && !a.matches(b.as_str()) && !a.matches(""));
    /// # Ok::<(), endoctl_host::monitor::MonitorError>(())
    /// ```
    pub fn random() -> Result<Self, MonitorError> {
        let mut bytes = [0u8; 16];
        getrandom::fill(&mut bytes).map_err(|e| MonitorError::Token(e.to_string()))?;
        Ok(Self(bytes.iter().map(|b| format!("{b:02x}")).collect()))
    }

    /// The token's text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Whether `given` is the token (comparing every byte whatever the first difference).
    pub fn matches(&self, given: &str) -> bool {
        let (a, b) = (self.0.as_bytes(), given.as_bytes());
        a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
    }
}
