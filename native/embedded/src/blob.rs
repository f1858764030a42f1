//! The frame blob of `frame_blob.py` (its docstring gives the layout), read without copying.

use sparsescan_kernel::Solver;

#[link_section = ".frame_blob"]
static BLOB: [u8; include_bytes!(env!("SPARSESCAN_EMBEDDED_BLOB")).len()] = *include_bytes!(env!("SPARSESCAN_EMBEDDED_BLOB"));

const MAGIC: &[u8; 4] = b"SSEB";
const VERSION: u32 = 1;

/// The 8-bit disparity, row-major.
pub struct Frame<'a> {
    pub height: usize,
    pub width: usize,
    pixels: &'a [u8],
}

impl Frame<'_> {
    /// The value at (`row`, `col`); None outside the frame.
    pub fn pixel(&self, row: usize, col: usize) -> Option<u8> {
        if col >= self.width {
            return None;
        }
        self.pixels.get(row.checked_mul(self.width)?.checked_add(col)?).copied()
    }
}

/// Which sampler a case runs.
pub enum Kind {
    /// `refine_knn` with this tau solver.
    TwoPass(Solver),
    /// The streaming sampler, tau given or (None) running.
    Streaming(Option<f64>),
}

/// One case and the host's pattern for it.
pub struct Case<'a> {
    pub kind: Kind,
    pub xi: f64,
    pub pilot_ratio: f64,
    pub count: usize,
    pub seed: u64,
    pub iterations: u32,
    pub tau: f64,
    pub nh: usize,
    pub nw: usize,
    pub selected: &'a [u8],
    s2: &'a [u8],
}

impl<'a> Case<'a> {
    /// S2's length.
    pub fn s2_len(&self) -> usize {
        self.s2.len() / 4
    }

    /// S2's flat indices in emission order.
    pub fn s2(&self) -> impl Iterator<Item = u32> + 'a {
        self.s2.chunks_exact(4).map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
    }

    /// `two-pass-xi0.1-exact`, `streaming-xi0.2-running`, ...
    pub fn write_name(&self, name: &mut crate::out::Name) {
        let xi: &[u8] = if self.xi == 0.1 {
            b"0.1"
        } else if self.xi == 0.2 {
            b"0.2"
        } else {
            b"other"
        };
        match self.kind {
            Kind::TwoPass(solver) => {
                name.push(b"two-pass-xi").push(xi).push(match solver {
                    Solver::Exact => b"-exact",
                    Solver::Bisection => b"-bisection",
                    Solver::Fixed => b"-fixed",
                });
            }
            Kind::Streaming(given) => {
                name.push(b"streaming-xi").push(xi).push(if given.is_some() { b"-given" } else { b"-running" });
            }
        }
    }
}

/// Reads the blob word by word.
struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    fn bytes(&mut self, n: usize) -> Result<&'a [u8], &'static [u8]> {
        if n > self.rest.len() {
            return Err(b"truncated");
        }
        let (head, tail) = self.rest.split_at(n);
        // Byte runs are padded to whole words.
        let pad = (4 - n % 4) % 4;
        self.rest = tail.get(pad..).unwrap_or(&[]);
        Ok(head)
    }

    fn u32(&mut self) -> Result<u32, &'static [u8]> {
        let b = self.bytes(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn size(&mut self) -> Result<usize, &'static [u8]> {
        Ok(self.u32()? as usize)
    }

    fn f64(&mut self) -> Result<f64, &'static [u8]> {
        let low = u64::from(self.u32()?);
        let high = u64::from(self.u32()?);
        Ok(f64::from_bits(low | (high << 32)))
    }
}

/// The cases after the frame.
pub struct Cases<'a> {
    reader: Reader<'a>,
    left: u32,
}

impl<'a> Cases<'a> {
    /// The next case, None after the last.
    pub fn next_case(&mut self) -> Result<Option<Case<'a>>, &'static [u8]> {
        if self.left == 0 {
            return Ok(None);
        }
        self.left -= 1;
        let r = &mut self.reader;
        let kind = r.u32()?;
        let xi = r.f64()?;
        let pilot_ratio = r.f64()?;
        let count = r.size()?;
        let solver = Solver::from_code(r.u32()?).map_err(|_| &b"unknown solver code"[..])?;
        let seed = u64::from(r.u32()?) | (u64::from(r.u32()?) << 32);
        let iterations = r.u32()?;
        let given = r.u32()? != 0;
        let given_tau = r.f64()?;
        let tau = r.f64()?;
        let nh = r.size()?;
        let nw = r.size()?;
        let selected_len = r.size()?;
        let selected = r.bytes(selected_len)?;
        let s2_len = r.size()?;
        let s2 = r.bytes(s2_len.checked_mul(4).ok_or(&b"S2 length overflows"[..])?)?;
        let kind = match kind {
            0 => Kind::TwoPass(solver),
            1 => Kind::Streaming(if given { Some(given_tau) } else { None }),
            _ => return Err(b"unknown case kind"),
        };
        Ok(Some(Case { kind, xi, pilot_ratio, count, seed, iterations, tau, nh, nw, selected, s2 }))
    }
}

/// The frame and its cases.
pub fn open() -> Result<(Frame<'static>, Cases<'static>), &'static [u8]> {
    let mut reader = Reader { rest: &BLOB };
    if reader.bytes(4)? != MAGIC {
        return Err(b"not a sparsescan frame blob (magic)");
    }
    if reader.u32()? != VERSION {
        return Err(b"unsupported blob version");
    }
    let height = reader.size()?;
    let width = reader.size()?;
    let pixels = reader.bytes(height.checked_mul(width).ok_or(&b"frame size overflows"[..])?)?;
    let left = reader.u32()?;
    Ok((Frame { height, width, pixels }, Cases { reader, left }))
}
