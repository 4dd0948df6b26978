//! A minimal word codec for plain-data state (FMU state serialization): every value is
//! one little-endian 64-bit word. Decoding checks every discriminant and count, so
//! foreign bytes give an error, never a panic or an invalid value.

/// Appends words.
#[derive(Debug, Default)]
pub struct WordWriter {
    pub words: Vec<u64>,
}

impl WordWriter {
    pub fn f64(&mut self, v: f64) {
        self.words.push(v.to_bits());
    }

    pub fn f64s(&mut self, v: &[f64]) {
        for &x in v {
            self.f64(x);
        }
    }

    pub fn u64(&mut self, v: u64) {
        self.words.push(v);
    }

    pub fn bool(&mut self, v: bool) {
        self.words.push(u64::from(v));
    }
}

/// Why decoding failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecodeError(pub String);

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Reads words back in the order they were written.
#[derive(Debug)]
pub struct WordReader<'a> {
    words: &'a [u64],
    position: usize,
}

impl<'a> WordReader<'a> {
    pub fn new(words: &'a [u64]) -> Self {
        Self { words, position: 0 }
    }

    pub fn u64(&mut self) -> Result<u64, DecodeError> {
        let w =
            self.words.get(self.position).copied().ok_or_else(|| {
                DecodeError(format!("state ends early at word {}", self.position))
            })?;
        self.position += 1;
        Ok(w)
    }

    pub fn f64(&mut self) -> Result<f64, DecodeError> {
        self.u64().map(f64::from_bits)
    }

    /// A finite `f64`; `what` names it in the error.
    pub fn finite(&mut self, what: &str) -> Result<f64, DecodeError> {
        let v = self.f64()?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(DecodeError(format!("{what} is not finite ({v})")))
        }
    }

    pub fn finite_array<const N: usize>(&mut self, what: &str) -> Result<[f64; N], DecodeError> {
        let mut a = [0.0; N];
        for x in &mut a {
            *x = self.finite(what)?;
        }
        Ok(a)
    }

    pub fn bool(&mut self) -> Result<bool, DecodeError> {
        match self.u64()? {
            0 => Ok(false),
            1 => Ok(true),
            w => Err(DecodeError(format!("expected a boolean, found {w}"))),
        }
    }

    /// A discriminant in `0..count`.
    pub fn index(&mut self, count: u64, what: &str) -> Result<u64, DecodeError> {
        let w = self.u64()?;
        if w < count {
            Ok(w)
        } else {
            Err(DecodeError(format!("{what} has the invalid code {w}")))
        }
    }

    /// The number of words read so far.
    pub fn position(&self) -> usize {
        self.position
    }

    /// The words read since `start` (a [`WordReader::position`]), for checks of a
    /// value's encoding against the values around it.
    pub fn read_since(&self, start: usize) -> &'a [u64] {
        &self.words[start.min(self.position)..self.position]
    }

    pub fn is_at_end(&self) -> bool {
        self.position == self.words.len()
    }
}
