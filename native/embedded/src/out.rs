//! Text output without `core::fmt` (whose machinery would add panic paths to the program).

use crate::platform;

const CAPACITY: usize = 256;

/// A line buffer written to the platform's console.
pub struct Out {
    line: [u8; CAPACITY],
    len: usize,
}

impl Out {
    pub fn new() -> Self {
        Out { line: [0; CAPACITY], len: 0 }
    }

    pub fn text(&mut self, text: &[u8]) -> &mut Self {
        for &byte in text {
            if self.len == CAPACITY {
                self.flush();
            }
            if let Some(slot) = self.line.get_mut(self.len) {
                *slot = byte;
                self.len += 1;
            }
        }
        self
    }

    pub fn int(&mut self, mut value: u64) -> &mut Self {
        let mut digits = [0u8; 20];
        let mut start = digits.len();
        loop {
            start -= 1;
            if let Some(d) = digits.get_mut(start) {
                *d = b'0' + (value % 10) as u8;
            }
            value /= 10;
            if value == 0 || start == 0 {
                break;
            }
        }
        self.text(digits.get(start..).unwrap_or(&[]))
    }

    pub fn line(&mut self) {
        self.text(b"\n");
        self.flush();
    }

    pub fn flush(&mut self) {
        platform::write(self.line.get(..self.len).unwrap_or(&[]));
        self.len = 0;
    }
}

/// A case's name, built once.
pub struct Name {
    bytes: [u8; 48],
    len: usize,
}

impl Name {
    pub fn new() -> Self {
        Name { bytes: [0; 48], len: 0 }
    }

    pub fn push(&mut self, text: &[u8]) -> &mut Self {
        for &byte in text {
            if let Some(slot) = self.bytes.get_mut(self.len) {
                *slot = byte;
                self.len += 1;
            }
        }
        self
    }

    pub fn as_bytes(&self) -> &[u8] {
        self.bytes.get(..self.len).unwrap_or(&[])
    }
}
