//! Grey images referenced by ROS yaml files: PGM (`P5`, `P2`) and PNG, recognised by content.
use std::path::Path;

use super::{check_budget, invalid, parse_err, MapError};

/// An 8-bit grey image, top row first.
pub(super) struct Gray {
    pub width: usize,
    pub height: usize,
    /// The value of white (255 for PNG).
    pub maxval: u16,
    /// `width * height` values in `0..=maxval`, top row first.
    pub pixels: Vec<u8>,
}

/// Decodes `bytes`, read from `path`, by their magic number; an image of more than `max_cells`
/// pixels is refused from its header, before its pixels are allocated.
pub(super) fn decode(path: &Path, bytes: &[u8], max_cells: u64) -> Result<Gray, MapError> {
    match bytes {
        [b'P', b'5', ..] | [b'P', b'2', ..] => decode_pgm(path, bytes, max_cells),
        [b'P', m @ (b'1' | b'3' | b'4' | b'6' | b'7'), ..] => Err(parse_err(
            path,
            1,
            1,
            format!(
                "unsupported Netpbm type 'P{}' (only grey PGM 'P5' and 'P2' are read)",
                *m as char
            ),
        )),
        [0x89, b'P', b'N', b'G', ..] => decode_png(path, bytes, max_cells),
        _ => Err(invalid(
            path,
            "unrecognised image format (expected PGM P5/P2 or PNG)",
        )),
    }
}

fn decode_png(path: &Path, bytes: &[u8], max_cells: u64) -> Result<Gray, MapError> {
    use ::image::ImageDecoder;
    let bad = |e: ::image::ImageError| invalid(path, format!("cannot decode PNG: {e}"));
    let decoder =
        ::image::codecs::png::PngDecoder::new(std::io::Cursor::new(bytes)).map_err(bad)?;
    // The header's size, checked before the pixels are decoded.
    let (w, h) = decoder.dimensions();
    check_budget(path, 0, 0, w as u64, h as u64, max_cells)?;
    let img = ::image::DynamicImage::from_decoder(decoder).map_err(bad)?;
    // Alpha is dropped here: see the module documentation.
    let luma = img.to_luma8();
    let (w, h) = (luma.width() as usize, luma.height() as usize);
    if w == 0 || h == 0 {
        return Err(invalid(path, format!("image is empty ({w} x {h} pixels)")));
    }
    Ok(Gray {
        width: w,
        height: h,
        maxval: 255,
        pixels: luma.into_raw(),
    })
}

// PGM is decoded here rather than by `image`'s `pnm` feature, which gets two cases wrong for
// maps (image 0.25.10, `codecs/pnm/decoder.rs`, `read_image`): it rescales every sample of an
// image whose maxval is not 255 to 0..=255 with `(v * 255 / maxval).round()`, which moves pixels
// across map_server's thresholds (maxval 100, v = 35: p = 0.65 exactly, unknown; rescaled to 89,
// p = 0.651, occupied) and destroys `mode: raw`, where the value itself is the occupancy in
// percent; and its header errors carry no line or column. PNG does go through `image`.

/// Cursor over a PGM file that tracks the line and column of text parts.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
    col: usize,
}

impl<'a> Cursor<'a> {
    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.pos).copied()
    }
    fn bump(&mut self) {
        if let Some(b) = self.peek() {
            self.pos += 1;
            if b == b'\n' {
                self.line += 1;
                self.col = 1;
            } else {
                self.col += 1;
            }
        }
    }
    /// Skips whitespace and `#` comments (to the end of their line).
    fn skip_space_and_comments(&mut self) {
        while let Some(b) = self.peek() {
            if b == b'#' {
                while self.peek().is_some_and(|b| b != b'\n') {
                    self.bump();
                }
            } else if b.is_ascii_whitespace() {
                self.bump();
            } else {
                break;
            }
        }
    }
    /// Reads an unsigned decimal number after optional whitespace and comments.
    fn number(
        &mut self,
        path: &Path,
        what: impl Fn() -> String,
    ) -> Result<(u64, usize, usize), MapError> {
        self.skip_space_and_comments();
        let (line, col) = (self.line, self.col);
        let start = self.pos;
        while self.peek().is_some_and(|b| b.is_ascii_digit()) {
            self.bump();
        }
        let digits = &self.bytes[start..self.pos];
        let after_ok = self
            .peek()
            .is_none_or(|b| b.is_ascii_whitespace() || b == b'#');
        if digits.is_empty() || !after_ok {
            let got = match self.bytes.get(start) {
                None => "end of file".to_string(),
                Some(&b) if b.is_ascii_graphic() => format!("'{}'", b as char),
                Some(&b) => format!("byte 0x{b:02x}"),
            };
            return Err(parse_err(
                path,
                line,
                col,
                format!("expected {}, got {got}", what()),
            ));
        }
        let v = std::str::from_utf8(digits)
            .ok()
            .and_then(|s| s.parse::<u64>().ok())
            .ok_or_else(|| parse_err(path, line, col, format!("{} is too large", what())))?;
        Ok((v, line, col))
    }
}

fn decode_pgm(path: &Path, bytes: &[u8], max_cells: u64) -> Result<Gray, MapError> {
    let plain = bytes[1] == b'2';
    let mut c = Cursor {
        bytes,
        pos: 2,
        line: 1,
        col: 3,
    };
    if c.peek()
        .is_some_and(|b| !(b.is_ascii_whitespace() || b == b'#'))
    {
        return Err(parse_err(
            path,
            1,
            3,
            "expected whitespace after the PGM magic number",
        ));
    }
    let (w, wl, wc) = c.number(path, || "the image width".to_string())?;
    let (h, hl, hc) = c.number(path, || "the image height".to_string())?;
    let (maxval, ml, mc) = c.number(path, || "the maximum grey value".to_string())?;
    if w == 0 {
        return Err(parse_err(path, wl, wc, "image width is 0"));
    }
    if h == 0 {
        return Err(parse_err(path, hl, hc, "image height is 0"));
    }
    if maxval == 0 {
        return Err(parse_err(
            path,
            ml,
            mc,
            "maximum grey value is 0 (expected 1..=255)",
        ));
    }
    if maxval > 255 {
        let msg = if maxval <= 65535 {
            format!("16-bit PGM (maximum grey value {maxval} > 255) is not supported; use 8 bits")
        } else {
            format!("maximum grey value {maxval} is out of range (expected 1..=255)")
        };
        return Err(parse_err(path, ml, mc, msg));
    }
    check_budget(path, wl, wc, w, h, max_cells)?;
    let n = usize::try_from(w)
        .ok()
        .zip(usize::try_from(h).ok())
        .and_then(|(w, h)| w.checked_mul(h))
        .filter(|&n| n <= isize::MAX as usize)
        .ok_or_else(|| {
            parse_err(
                path,
                wl,
                wc,
                format!("image of {w} x {h} pixels is too large"),
            )
        })?;
    let (width, height) = (w as usize, h as usize);
    let maxval = maxval as u16;

    let pixels = if plain {
        // P2: whitespace-separated decimal values.
        let mut px = Vec::with_capacity(n.min(bytes.len()));
        for i in 0..n {
            let what = || {
                format!(
                    "pixel {} of {n} (row {}, column {})",
                    i + 1,
                    i / width,
                    i % width
                )
            };
            let (v, l, col) = c.number(path, what)?;
            if v > maxval as u64 {
                return Err(parse_err(
                    path,
                    l,
                    col,
                    format!("pixel value {v} exceeds the maximum grey value {maxval}"),
                ));
            }
            px.push(v as u8);
        }
        c.skip_space_and_comments();
        if c.pos != bytes.len() {
            return Err(parse_err(
                path,
                c.line,
                c.col,
                format!("unexpected data after the {n} pixels of a {width} x {height} image"),
            ));
        }
        px
    } else {
        // P5: exactly one whitespace byte, then width * height bytes.
        match c.peek() {
            Some(b) if b.is_ascii_whitespace() => c.bump(),
            _ => {
                return Err(parse_err(
                    path,
                    c.line,
                    c.col,
                    "expected one whitespace byte after the maximum grey value",
                ))
            }
        }
        let payload = &bytes[c.pos..];
        if payload.len() != n {
            return Err(invalid(
                path,
                format!(
                    "pixel data has {} bytes, expected {width} x {height} = {n} (header ends at byte {})",
                    payload.len(),
                    c.pos
                ),
            ));
        }
        if let Some(i) = payload.iter().position(|&v| v as u16 > maxval) {
            return Err(invalid(
                path,
                format!(
                    "pixel at row {}, column {} has value {} above the maximum grey value {maxval}",
                    i / width,
                    i % width,
                    payload[i]
                ),
            ));
        }
        payload.to_vec()
    };
    Ok(Gray {
        width,
        height,
        maxval,
        pixels,
    })
}
