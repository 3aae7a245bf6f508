//! Consistent Overhead Byte Stuffing (Cheshire & Baker, IEEE/ACM ToN 7(2), 1999).
//!
//! Removes every 0x00 from a packet so 0x00 can delimit frames: after any corruption
//! the decoder is back in step at the next delimiter.

use thiserror::Error;

/// Why a COBS block could not be decoded.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum CobsError {
    /// A code byte of 0x00 appeared inside a block (cannot happen in valid COBS).
    #[error("COBS block holds a zero byte at offset {0}")]
    ZeroInBlock(usize),
    /// A code byte points past the end of the block.
    #[error("COBS code at offset {offset} runs {over} bytes past the end")]
    Overrun { offset: usize, over: usize },
    /// The output buffer is too small.
    #[error("COBS output needs more than {0} bytes")]
    OutputFull(usize),
}

/// Encodes `input` into `out` (without the trailing delimiter); returns bytes written.
/// `out` must hold `input.len() + input.len() / 254 + 1` bytes.
pub fn cobs_encode(input: &[u8], out: &mut [u8]) -> usize {
    let mut code_pos = 0;
    let mut write = 1;
    let mut code: u8 = 1;
    for &b in input {
        if b == 0 {
            out[code_pos] = code;
            code_pos = write;
            write += 1;
            code = 1;
        } else {
            out[write] = b;
            write += 1;
            code += 1;
            if code == 0xFF {
                out[code_pos] = code;
                code_pos = write;
                write += 1;
                code = 1;
            }
        }
    }
    out[code_pos] = code;
    write
}

/// Decodes one COBS block (delimiter already stripped) into `out`; returns bytes written.
pub fn cobs_decode(input: &[u8], out: &mut [u8]) -> Result<usize, CobsError> {
    let mut read = 0;
    let mut write = 0;
    while read < input.len() {
        let code = input[read];
        if code == 0 {
            return Err(CobsError::ZeroInBlock(read));
        }
        let run = usize::from(code) - 1;
        if read + 1 + run > input.len() {
            return Err(CobsError::Overrun {
                offset: read,
                over: read + 1 + run - input.len(),
            });
        }
        for &b in &input[read + 1..read + 1 + run] {
            if b == 0 {
                return Err(CobsError::ZeroInBlock(read));
            }
            if write >= out.len() {
                return Err(CobsError::OutputFull(out.len()));
            }
            out[write] = b;
            write += 1;
        }
        read += 1 + run;
        // A full block (0xFF) carries no implied zero; the final block drops its zero.
        if code != 0xFF && read < input.len() {
            if write >= out.len() {
                return Err(CobsError::OutputFull(out.len()));
            }
            out[write] = 0;
            write += 1;
        }
    }
    Ok(write)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip(data: &[u8]) {
        let mut enc = vec![0u8; data.len() + data.len() / 254 + 1];
        let n = cobs_encode(data, &mut enc);
        assert!(!enc[..n].contains(&0), "encoded {data:?} holds a zero");
        let mut dec = vec![0u8; data.len() + 1];
        let m = cobs_decode(&enc[..n], &mut dec).unwrap();
        assert_eq!(&dec[..m], data);
    }

    #[test]
    fn wikipedia_examples() {
        // Examples from the COBS paper / common reference table.
        let mut out = [0u8; 8];
        let n = cobs_encode(&[0x00], &mut out);
        assert_eq!(&out[..n], &[0x01, 0x01]);
        let n = cobs_encode(&[0x11, 0x22, 0x00, 0x33], &mut out);
        assert_eq!(&out[..n], &[0x03, 0x11, 0x22, 0x02, 0x33]);
        let n = cobs_encode(&[0x11, 0x00, 0x00, 0x00], &mut out);
        assert_eq!(&out[..n], &[0x02, 0x11, 0x01, 0x01, 0x01]);
    }

    #[test]
    fn roundtrips() {
        roundtrip(&[]);
        roundtrip(&[0, 0, 0]);
        roundtrip(&(1..=255).collect::<Vec<u8>>());
        roundtrip(&(0..=255).collect::<Vec<u8>>());
        roundtrip(&[7u8; 600]);
    }

    #[test]
    fn rejects_overrun_and_zero() {
        let mut out = [0u8; 16];
        assert!(matches!(
            cobs_decode(&[0x05, 1, 2], &mut out),
            Err(CobsError::Overrun { .. })
        ));
        assert_eq!(
            cobs_decode(&[0x03, 1, 0], &mut out),
            Err(CobsError::ZeroInBlock(0))
        );
    }
}
