//! Semihosting console output for the QEMU board without `core::fmt`: the boot line,
//! the panic and fault reports are strings and integers written piece by piece, so
//! the formatting machinery (`Formatter`, padding, `Display` of the integer types)
//! stays out of the image.

use cortex_m_semihosting::hio;

/// A piece of a console line.
#[derive(Clone, Copy)]
pub enum Part<'a> {
    /// Text as it is.
    Str(&'a str),
    /// An unsigned integer in decimal.
    Dec(u32),
    /// A signed integer in decimal.
    Int(i32),
    /// An unsigned integer as `0x` and eight hexadecimal digits.
    Hex(u32),
}

/// Writes the parts and a newline on the host's standard output (nothing when no
/// debugger/host answers).
pub fn line(parts: &[Part<'_>]) {
    let Ok(mut out) = hio::hstdout() else {
        return;
    };
    for p in parts {
        let mut buf = [0u8; 11];
        let bytes: &[u8] = match *p {
            Part::Str(s) => s.as_bytes(),
            Part::Dec(n) => decimal(n, false, &mut buf),
            Part::Int(n) => decimal(n.unsigned_abs(), n < 0, &mut buf),
            Part::Hex(n) => hex(n, &mut buf),
        };
        let _ = out.write_all(bytes);
    }
    let _ = out.write_all(b"\n");
}

/// `n` in decimal (with a leading `-` when `negative`), right-aligned in `buf`.
fn decimal(mut n: u32, negative: bool, buf: &mut [u8; 11]) -> &[u8] {
    let mut at = buf.len();
    loop {
        at -= 1;
        // `n % 10 < 10`: the cast keeps the digit.
        #[allow(clippy::cast_possible_truncation)]
        let d = (n % 10) as u8;
        if let Some(b) = buf.get_mut(at) {
            *b = b'0' + d;
        }
        n /= 10;
        if n == 0 || at == 1 {
            break;
        }
    }
    if negative {
        at -= 1;
        if let Some(b) = buf.get_mut(at) {
            *b = b'-';
        }
    }
    buf.get(at..).unwrap_or(&[])
}

/// `0x` and the eight hexadecimal digits of `n`.
fn hex(n: u32, buf: &mut [u8; 11]) -> &[u8] {
    const DIGITS: &[u8; 16] = b"0123456789abcdef";
    for (i, b) in buf.iter_mut().take(10).enumerate() {
        *b = match i {
            0 => b'0',
            1 => b'x',
            _ => {
                let nibble = (n >> (36 - 4 * i)) & 0xF;
                DIGITS.get(nibble as usize).copied().unwrap_or(b'?')
            }
        };
    }
    buf.get(..10).unwrap_or(&[])
}
