//! The header checks the Khronos glTF-Validator makes of an image's data, which an
//! output inherits when the image is copied through: the format its first bytes name,
//! and for PNG, JPEG and WebP whether the header reads to its end. A PNG must reach its
//! first `IDAT` after an `IHDR` of 13 bytes (and `cHRM`, `sRGB`, `pHYs`, `gAMA` chunks of
//! their sizes); a JPEG's marker segments must reach a start-of-frame with one or three
//! colour channels; a WebP's first chunk must be `VP8 `, `VP8L` or `VP8X`. Data that
//! ends first is `IMAGE_UNEXPECTED_EOS` to the validator, data that breaks a rule
//! `IMAGE_DATA_INVALID`; neither decodes a pixel.

/// What the header of an image's data says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Header {
    /// A header of this MIME type that reads to its end.
    Read(&'static str),
    /// No format the validator reads (fewer than 14 bytes, KTX2, GIF, …): only a
    /// warning to it.
    Unrecognized,
    /// The data ends before the header does.
    Truncated,
    /// The header breaks a rule of its format (what, in the validator's words).
    Invalid(&'static str),
}

/// Reads the header of `data`, all of an image's bytes (or its first bytes, when
/// [`Header::Truncated`] only means that more are to be read).
pub fn read(data: &[u8]) -> Header {
    // Valid images of every format read are at least this long; WebP needs all of it.
    if data.len() < 14 {
        return Header::Unrecognized;
    }
    if data.starts_with(&[0xFF, 0xD8, 0xFF]) {
        jpeg(data)
    } else if data.starts_with(b"\x89PNG\r\n\x1a\n") {
        png(data)
    } else if data.starts_with(b"RIFF") && &data[8..14] == b"WEBPVP" {
        webp(data)
    } else {
        Header::Unrecognized
    }
}

fn be32(data: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_be_bytes(data.get(at..at + 4)?.try_into().ok()?))
}

/// Chunks from the signature on, up to the first `IDAT`.
fn png(data: &[u8]) -> Header {
    let mut at = 8usize;
    let mut has_header = false;
    loop {
        let (Some(length), Some(kind)) = (be32(data, at), be32(data, at + 4)) else { return Header::Truncated };
        let wrong_length = match &kind.to_be_bytes() {
            b"IHDR" => {
                has_header = true;
                length != 13
            }
            b"cHRM" => length != 32,
            b"sRGB" => length != 1,
            b"pHYs" => length != 9,
            b"gAMA" => length != 4,
            b"IDAT" if has_header => return Header::Read("image/png"),
            b"IDAT" => return Header::Invalid("PNG header not found."),
            _ => false,
        };
        if wrong_length {
            return Header::Invalid("Wrong chunk length.");
        }
        // The chunk's data and its CRC.
        at = match (at as u64 + 8 + length as u64 + 4).try_into() {
            Ok(next) if next <= data.len() => next,
            _ => return Header::Truncated,
        };
    }
}

/// Marker segments up to the first start-of-frame, read as the validator reads them:
/// after a segment, bytes that start no segment (fill `FF`s, `SOI`, `EOI`, restarts,
/// `TEM`) are passed over, and the next byte names the next segment.
fn jpeg(data: &[u8]) -> Header {
    let is_frame = |m: u8| (m & 0xF0 == 0xC0 && !matches!(m, 0xC4 | 0xC8 | 0xCC)) || m == 0xDE;
    let has_segment = |m: u8| !(m == 0x01 || m & 0xF8 == 0xD0 || m == 0xD8 || m == 0xD9 || m == 0xFF);
    let mut at = 1;
    loop {
        let Some(&marker) = data.get(at) else { return Header::Truncated };
        at += 1;
        if !has_segment(marker) {
            continue;
        }
        let Some(length) = data.get(at..at + 2).map(|b| u16::from_be_bytes([b[0], b[1]]) as usize) else {
            return Header::Truncated;
        };
        if length < 2 {
            return Header::Invalid("Invalid JPEG marker segment length.");
        }
        at += 2;
        let Some(segment) = data.get(at..at + length - 2) else { return Header::Truncated };
        if is_frame(marker) {
            return match segment.get(5) {
                Some(1 | 3) => Header::Read("image/jpeg"),
                Some(_) => Header::Invalid("Invalid number of JPEG color channels."),
                None => Header::Invalid("JPEG start-of-frame segment too short."),
            };
        }
        at += length - 2;
    }
}

/// The RIFF header and the first chunk's, which tell the size.
fn webp(data: &[u8]) -> Header {
    let needed = if data[15] == b'L' { 25 } else { 30 };
    if data.len() < needed {
        return Header::Truncated;
    }
    match &data[12..16] {
        b"VP8 " | b"VP8L" | b"VP8X" => Header::Read("image/webp"),
        _ => Header::Invalid("Wrong WebP header."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PNG of `chunks` (kind, data), with zero CRCs (the validator does not read them).
    fn png_of(chunks: &[(&[u8; 4], &[u8])]) -> Vec<u8> {
        let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
        for (kind, data) in chunks {
            out.extend((data.len() as u32).to_be_bytes());
            out.extend(*kind);
            out.extend(*data);
            out.extend([0; 4]);
        }
        out
    }

    #[test]
    fn png_headers_read_to_the_first_idat() {
        let ihdr: &[u8] = &[0, 0, 0, 2, 0, 0, 0, 2, 8, 6, 0, 0, 0];
        let good = png_of(&[(b"IHDR", ihdr), (b"sRGB", &[0]), (b"tEXt", b"hello"), (b"IDAT", &[1, 2, 3])]);
        assert_eq!(read(&good), Header::Read("image/png"));
        assert_eq!(read(&good[..good.len() - 12]), Header::Truncated);
        assert_eq!(read(&png_of(&[(b"IHDR", &ihdr[..12]), (b"IDAT", &[])])), Header::Invalid("Wrong chunk length."));
        assert_eq!(read(&png_of(&[(b"gAMA", &[0; 3]), (b"IDAT", &[])])), Header::Invalid("Wrong chunk length."));
        assert_eq!(read(&png_of(&[(b"tEXt", b"x"), (b"IDAT", &[])])), Header::Invalid("PNG header not found."));
    }

    #[test]
    fn jpeg_headers_read_to_the_start_of_frame() {
        let app0 = [0xFF, 0xE0, 0x00, 0x04, 0xAA, 0xBB];
        let frame = |channels: u8| [0xFF, 0xC0, 0x00, 0x08, 8, 0, 2, 0, 2, channels];
        let jpeg = |channels: u8| [&[0xFF, 0xD8][..], &app0, &[0xFF, 0xFF], &frame(channels)].concat();
        assert_eq!(read(&jpeg(3)), Header::Read("image/jpeg"));
        assert_eq!(read(&jpeg(1)), Header::Read("image/jpeg"));
        assert_eq!(read(&jpeg(4)), Header::Invalid("Invalid number of JPEG color channels."));
        assert_eq!(read(&jpeg(3)[..16]), Header::Truncated);
        let short = [&[0xFF, 0xD8][..], &[0xFF, 0xE0, 0x00, 0x01], &[0; 10]].concat();
        assert_eq!(read(&short), Header::Invalid("Invalid JPEG marker segment length."));
    }

    #[test]
    fn webp_headers_name_a_known_first_chunk() {
        let mut lossless = b"RIFF\x1a\x00\x00\x00WEBPVP8L\x0d\x00\x00\x00\x2f\x00\x00\x00\x10\x07\x10\x11\x11".to_vec();
        assert_eq!(read(&lossless), Header::Read("image/webp"));
        assert_eq!(read(&lossless[..20]), Header::Truncated);
        lossless[15] = b'Q';
        lossless.extend([0; 8]);
        assert_eq!(read(&lossless), Header::Invalid("Wrong WebP header."));
        assert_eq!(read(b"GIF89a\x01\x00\x01\x00\x00\x00\x00\x00"), Header::Unrecognized);
        assert_eq!(read(b"\x89PNG\r\n"), Header::Unrecognized);
    }
}
