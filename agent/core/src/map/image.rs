//! Decoding of map images into a neutral [`MapImage`]: PGM (`P2` ASCII and `P5` binary, maxval
//! 1–255 as 8-bit and 256–65535 as 16-bit big-endian samples) and PNG (grey, grey+alpha, RGB,
//! RGBA, palette expanded to RGB(A), 1–16 bit).
//!
//! The format is recognised by its magic bytes, not by the file name. Samples are kept as they
//! are stored, together with the largest value they can take (PGM maxval, or 255 / 65535 for
//! PNG), so that [`super::map_server`] can apply map_server's rules without a lossy conversion.
//!
//! This module knows nothing about occupancy, thresholds or YAML.

use std::fmt;
use std::path::{Path, PathBuf};

use thiserror::Error;

/// The channels stored for each pixel, in storage order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelLayout {
    /// one grey sample
    Grey,
    /// grey, then alpha
    GreyAlpha,
    /// red, green, blue
    Rgb,
    /// red, green, blue, then alpha
    Rgba,
}

impl PixelLayout {
    /// Samples per pixel, alpha included.
    pub const fn channel_count(self) -> usize {
        match self {
            Self::Grey => 1,
            Self::GreyAlpha => 2,
            Self::Rgb => 3,
            Self::Rgba => 4,
        }
    }

    /// Samples per pixel that carry colour (alpha excluded): 1 or 3.
    pub const fn colour_channel_count(self) -> usize {
        match self {
            Self::Grey | Self::GreyAlpha => 1,
            Self::Rgb | Self::Rgba => 3,
        }
    }

    /// Whether the last sample of each pixel is alpha (`max_value` = opaque).
    pub const fn has_alpha(self) -> bool {
        matches!(self, Self::GreyAlpha | Self::Rgba)
    }
}

/// A decoded image: `width × height` pixels, row 0 at the TOP, each pixel
/// [`PixelLayout::channel_count`] samples in `0..=max_value`.
///
/// Valid by construction: the sample count matches the size and layout, `max_value > 0`, and no
/// sample exceeds `max_value`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MapImage {
    width: usize,
    height: usize,
    max_value: u16,
    layout: PixelLayout,
    samples: Vec<u16>,
}

/// One pixel of a [`MapImage`], as needed by map_server's rules.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelSamples {
    /// sum of the colour samples (1 grey or 3 RGB samples)
    pub colour_sum: u32,
    /// alpha sample, `max_value` = opaque; `None` for images without alpha
    pub alpha: Option<u16>,
}

impl MapImage {
    /// An image from its samples (row-major, row 0 at the top, channels interleaved).
    pub fn new(
        width: usize,
        height: usize,
        max_value: u16,
        layout: PixelLayout,
        samples: Vec<u16>,
    ) -> Result<Self, ImageProblem> {
        if width == 0 || height == 0 {
            return Err(ImageProblem::EmptyImage { width, height });
        }
        if max_value == 0 {
            return Err(ImageProblem::MaxvalOutOfRange { maxval: 0 });
        }
        let expected = sample_count(width, height, layout.channel_count())?;
        if samples.len() != expected {
            return Err(ImageProblem::Truncated {
                expected: expected as u64,
                found: samples.len() as u64,
                unit: "samples",
            });
        }
        if let Some((index, &value)) = samples.iter().enumerate().find(|(_, v)| **v > max_value) {
            return Err(ImageProblem::SampleAboveMaxval {
                value: u32::from(value),
                maxval: u32::from(max_value),
                sample_index: index,
            });
        }
        Ok(Self {
            width,
            height,
            max_value,
            layout,
            samples,
        })
    }

    /// Pixels per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The value of a full-intensity sample (white, or opaque alpha).
    pub fn max_value(&self) -> u16 {
        self.max_value
    }

    /// Which channels each pixel holds.
    pub fn layout(&self) -> PixelLayout {
        self.layout
    }

    /// All samples, row-major, row 0 at the top, channels interleaved.
    pub fn samples(&self) -> &[u16] {
        &self.samples
    }

    /// The rows of samples, top row first.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = &[u16]> + DoubleEndedIterator {
        self.samples
            .chunks_exact(self.width * self.layout.channel_count())
    }

    /// The samples of one pixel, `None` outside the image (`y = 0` is the top row).
    pub fn pixel(&self, x: usize, y: usize) -> Option<PixelSamples> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let n = self.layout.channel_count();
        let start = (y * self.width + x) * n;
        self.samples
            .get(start..start + n)
            .map(|s| pixel_samples(s, self.layout))
    }

    /// Brightness of one pixel in `[0, 1]`: the mean of its colour samples over `max_value`
    /// (alpha ignored). `None` outside the image.
    pub fn shade(&self, x: usize, y: usize) -> Option<f64> {
        let pixel = self.pixel(x, y)?;
        let full = self.layout.colour_channel_count() as f64 * f64::from(self.max_value);
        Some(f64::from(pixel.colour_sum) / full)
    }
}

/// Splits the samples of one pixel (exactly `layout.channel_count()` of them) into colour sum
/// and alpha.
pub(crate) fn pixel_samples(samples: &[u16], layout: PixelLayout) -> PixelSamples {
    let colour = samples.get(..layout.colour_channel_count()).unwrap_or(&[]);
    PixelSamples {
        colour_sum: colour.iter().map(|&v| u32::from(v)).sum(),
        alpha: if layout.has_alpha() {
            samples.last().copied()
        } else {
            None
        },
    }
}

/// The most pixels a map image may have (5000 × 5000: a 250 m square at 5 cm), checked
/// against the header before anything is allocated.
pub const MAX_CELLS: usize = 25_000_000;

fn sample_count(width: usize, height: usize, channels: usize) -> Result<usize, ImageProblem> {
    width
        .checked_mul(height)
        .filter(|&cells| cells <= MAX_CELLS)
        .and_then(|n| n.checked_mul(channels))
        .ok_or(ImageProblem::TooLarge { width, height })
}

/// An image file that could not be read or decoded; names the file.
#[derive(Debug, Error)]
#[error("image {}: {problem}", path.display())]
pub struct ImageError {
    /// the file that was read
    pub path: PathBuf,
    /// what is wrong with it
    pub problem: ImageProblem,
}

/// What is wrong with an image's bytes (see [`ImageError`] for the file name).
#[derive(Debug, Error)]
pub enum ImageProblem {
    /// The file could not be read.
    #[error("cannot read the file: {0}")]
    Io(std::io::Error),
    /// Neither PGM nor PNG.
    #[error("not a PGM (P2/P5) or PNG image: bad magic {magic}")]
    BadMagic {
        /// the first bytes of the file, escaped
        magic: String,
    },
    /// A Netpbm format other than PGM.
    #[error("Netpbm format {magic} is not supported; use PGM (P2 or P5) or PNG")]
    UnsupportedNetpbm {
        /// `P1`, `P3`, `P4`, `P6`, `P7`
        magic: String,
    },
    /// The PGM header lacks a field or holds something that is not a number.
    #[error("PGM header: {field} {problem}")]
    BadHeader {
        /// `width`, `height` or `maxval`
        field: &'static str,
        /// e.g. "is missing (file ends in the header)" or "`abc` is not a decimal number"
        problem: String,
    },
    /// maxval outside 1..=65535.
    #[error("PGM maxval {maxval} is out of range (must be 1..=65535)")]
    MaxvalOutOfRange {
        /// the maxval as written
        maxval: u64,
    },
    /// Width or height zero.
    #[error("image is empty ({width}×{height} pixels)")]
    EmptyImage {
        /// pixels per row
        width: usize,
        /// rows
        height: usize,
    },
    /// Width × height does not fit in memory.
    #[error("image of {width}×{height} pixels is too large (width × height at most {MAX_CELLS})")]
    TooLarge {
        /// pixels per row
        width: usize,
        /// rows
        height: usize,
    },
    /// The pixel data ends early.
    #[error("truncated pixel data: expected {expected} {unit}, found {found}")]
    Truncated {
        /// how many the header promises
        expected: u64,
        /// how many there are
        found: u64,
        /// `bytes` or `samples`
        unit: &'static str,
    },
    /// An ASCII sample is not a decimal number.
    #[error("P2 sample {sample_index}: {token} is not a decimal number")]
    BadSample {
        /// the offending token
        token: String,
        /// index of the sample, row-major from the top-left
        sample_index: usize,
    },
    /// A sample is larger than maxval.
    #[error("sample {sample_index} is {value}, above maxval {maxval}")]
    SampleAboveMaxval {
        /// the sample
        value: u32,
        /// the header's maxval
        maxval: u32,
        /// index of the sample, row-major from the top-left
        sample_index: usize,
    },
    /// The PNG decoder failed.
    #[error("PNG: {0}")]
    Png(png::DecodingError),
    /// A PNG whose decoded layout is not one this loader understands.
    #[error("PNG: unsupported decoded format {color_type:?} at {bit_depth:?}")]
    UnsupportedPng {
        /// colour type after expansion
        color_type: png::ColorType,
        /// bit depth after expansion
        bit_depth: png::BitDepth,
    },
}

/// Reads and decodes an image file (PGM or PNG, by content).
pub fn read_image(path: &Path) -> Result<MapImage, ImageError> {
    let error = |problem| ImageError {
        path: path.to_path_buf(),
        problem,
    };
    let bytes = std::fs::read(path).map_err(|e| error(ImageProblem::Io(e)))?;
    decode_image(&bytes).map_err(error)
}

/// Decodes an image held in memory (PGM or PNG, by content).
pub fn decode_image(bytes: &[u8]) -> Result<MapImage, ImageProblem> {
    const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
    match bytes {
        [b'P', b'2', ..] => decode_pgm(bytes, PgmEncoding::Ascii),
        [b'P', b'5', ..] => decode_pgm(bytes, PgmEncoding::Binary),
        [b'P', digit @ b'1'..=b'7', ..] => Err(ImageProblem::UnsupportedNetpbm {
            magic: format!("P{}", char::from(*digit)),
        }),
        _ if bytes.starts_with(PNG_SIGNATURE) => decode_png(bytes),
        _ => Err(ImageProblem::BadMagic {
            magic: Escaped(bytes.get(..8).unwrap_or(bytes)).to_string(),
        }),
    }
}

/// At most the first 16 bytes of a token, as an error quotes it.
fn excerpt(token: &[u8]) -> &[u8] {
    token.get(..16).unwrap_or(token)
}

/// Bytes shown as an escaped string literal, for error messages.
struct Escaped<'a>(&'a [u8]);

impl fmt::Display for Escaped<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "\"{}\"", self.0.escape_ascii())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PgmEncoding {
    Ascii,
    Binary,
}

/// Netpbm whitespace: space, tab, LF, VT, FF, CR.
fn is_pnm_whitespace(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | 0x0b | 0x0c | b'\r')
}

/// A reader over the tokens of a Netpbm header (and of P2 pixel data), skipping whitespace and
/// `#` comments (which run to the end of the line) wherever they occur.
struct Tokens<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Tokens<'a> {
    fn skip_comment(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            self.pos += 1;
            if b == b'\n' || b == b'\r' {
                break;
            }
        }
    }

    fn skip_space_and_comments(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            if is_pnm_whitespace(b) {
                self.pos += 1;
            } else if b == b'#' {
                self.skip_comment();
            } else {
                break;
            }
        }
    }

    /// The next token, or `None` at the end of the data. A token ends at whitespace or `#`.
    fn next_token(&mut self) -> Option<&'a [u8]> {
        self.skip_space_and_comments();
        let rest = self.bytes.get(self.pos..)?;
        let len = rest
            .iter()
            .position(|&b| is_pnm_whitespace(b) || b == b'#')
            .unwrap_or(rest.len());
        if len == 0 {
            return None;
        }
        self.pos += len;
        rest.get(..len)
    }

    fn header_number(&mut self, field: &'static str) -> Result<u64, ImageProblem> {
        let token = self.next_token().ok_or_else(|| ImageProblem::BadHeader {
            field,
            problem: "is missing (the file ends in the header)".into(),
        })?;
        parse_decimal(token).ok_or_else(|| ImageProblem::BadHeader {
            field,
            problem: format!("{} is not a decimal number", Escaped(excerpt(token))),
        })
    }
}

/// A non-negative decimal number, saturating at `u64::MAX` (callers range-check it).
fn parse_decimal(token: &[u8]) -> Option<u64> {
    if token.is_empty() || !token.iter().all(u8::is_ascii_digit) {
        return None;
    }
    Some(token.iter().fold(0u64, |n, &d| {
        n.saturating_mul(10).saturating_add(u64::from(d - b'0'))
    }))
}

fn decode_pgm(bytes: &[u8], encoding: PgmEncoding) -> Result<MapImage, ImageProblem> {
    let mut tokens = Tokens { bytes, pos: 2 };
    let width = tokens.header_number("width")?;
    let height = tokens.header_number("height")?;
    let maxval = tokens.header_number("maxval")?;
    let max_value = match u16::try_from(maxval) {
        Ok(m) if m > 0 => m,
        _ => return Err(ImageProblem::MaxvalOutOfRange { maxval }),
    };
    let (width, height) = match (usize::try_from(width), usize::try_from(height)) {
        (Ok(w), Ok(h)) => (w, h),
        _ => {
            return Err(ImageProblem::TooLarge {
                width: usize::MAX,
                height: usize::MAX,
            });
        }
    };
    if width == 0 || height == 0 {
        return Err(ImageProblem::EmptyImage { width, height });
    }
    let count = sample_count(width, height, 1)?;
    let samples = match encoding {
        PgmEncoding::Ascii => ascii_samples(&mut tokens, count, max_value)?,
        PgmEncoding::Binary => {
            // Exactly one whitespace byte separates maxval from the raster; a comment there
            // (rare, but seen) ends with its newline.
            match bytes.get(tokens.pos) {
                Some(b'#') => tokens.skip_comment(),
                Some(_) => tokens.pos += 1,
                None => {}
            }
            let raster = bytes.get(tokens.pos..).unwrap_or(&[]);
            binary_samples(raster, count, max_value)?
        }
    };
    MapImage::new(width, height, max_value, PixelLayout::Grey, samples)
}

fn ascii_samples(
    tokens: &mut Tokens<'_>,
    count: usize,
    max_value: u16,
) -> Result<Vec<u16>, ImageProblem> {
    let mut samples = Vec::with_capacity(count);
    for sample_index in 0..count {
        let token = tokens.next_token().ok_or(ImageProblem::Truncated {
            expected: count as u64,
            found: sample_index as u64,
            unit: "samples",
        })?;
        let value = parse_decimal(token).ok_or_else(|| ImageProblem::BadSample {
            token: Escaped(excerpt(token)).to_string(),
            sample_index,
        })?;
        match u16::try_from(value) {
            Ok(v) if v <= max_value => samples.push(v),
            _ => {
                return Err(ImageProblem::SampleAboveMaxval {
                    value: u32::try_from(value).unwrap_or(u32::MAX),
                    maxval: u32::from(max_value),
                    sample_index,
                });
            }
        }
    }
    Ok(samples)
}

fn binary_samples(raster: &[u8], count: usize, max_value: u16) -> Result<Vec<u16>, ImageProblem> {
    let bytes_per_sample = if max_value > 255 { 2 } else { 1 };
    let needed = count
        .checked_mul(bytes_per_sample)
        .ok_or(ImageProblem::TooLarge {
            width: count,
            height: 1,
        })?;
    // Bytes after the raster (a second image, trailing garbage) are ignored, as netpbm does.
    let raster = raster.get(..needed).ok_or(ImageProblem::Truncated {
        expected: needed as u64,
        found: raster.len() as u64,
        unit: "bytes",
    })?;
    // Range checks against maxval happen once, in `MapImage::new`.
    Ok(if bytes_per_sample == 2 {
        be_u16_samples(raster).collect()
    } else {
        raster.iter().map(|&b| u16::from(b)).collect()
    })
}

/// Big-endian 16-bit samples (an odd trailing byte is ignored; callers pass even lengths).
fn be_u16_samples(bytes: &[u8]) -> impl Iterator<Item = u16> + '_ {
    let (pairs, _) = bytes.as_chunks::<2>();
    pairs.iter().map(|&pair| u16::from_be_bytes(pair))
}

fn decode_png(bytes: &[u8]) -> Result<MapImage, ImageProblem> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    // Palette → RGB(A), tRNS → alpha, 1/2/4-bit grey → 8-bit; 16-bit stays 16-bit.
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(ImageProblem::Png)?;
    let (width, height) = {
        let info = reader.info();
        (info.width as usize, info.height as usize)
    };
    // the header's size is checked before the buffer is allocated
    sample_count(width, height, 1)?;
    let size = reader
        .output_buffer_size()
        .ok_or(ImageProblem::TooLarge { width, height })?;
    let mut buffer = vec![0; size];
    let frame = reader.next_frame(&mut buffer).map_err(ImageProblem::Png)?;
    let layout = match frame.color_type {
        png::ColorType::Grayscale => PixelLayout::Grey,
        png::ColorType::GrayscaleAlpha => PixelLayout::GreyAlpha,
        png::ColorType::Rgb => PixelLayout::Rgb,
        png::ColorType::Rgba => PixelLayout::Rgba,
        png::ColorType::Indexed => {
            return Err(ImageProblem::UnsupportedPng {
                color_type: frame.color_type,
                bit_depth: frame.bit_depth,
            });
        }
    };
    let (width, height) = (frame.width as usize, frame.height as usize);
    let count = sample_count(width, height, layout.channel_count())?;
    let (max_value, bytes_per_sample) = match frame.bit_depth {
        png::BitDepth::Eight => (255, 1),
        png::BitDepth::Sixteen => (u16::MAX, 2),
        other => {
            return Err(ImageProblem::UnsupportedPng {
                color_type: frame.color_type,
                bit_depth: other,
            });
        }
    };
    let row_bytes = width * layout.channel_count() * bytes_per_sample;
    let mut samples = Vec::with_capacity(count);
    for row in buffer.chunks(frame.line_size.max(1)).take(height) {
        let row = row.get(..row_bytes).ok_or(ImageProblem::Truncated {
            expected: row_bytes as u64,
            found: row.len() as u64,
            unit: "bytes",
        })?;
        if bytes_per_sample == 2 {
            samples.extend(be_u16_samples(row));
        } else {
            samples.extend(row.iter().map(|&b| u16::from(b)));
        }
    }
    MapImage::new(width, height, max_value, layout, samples)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grey(image: &MapImage) -> Vec<u16> {
        assert_eq!(image.layout(), PixelLayout::Grey);
        image.samples().to_vec()
    }

    #[test]
    fn a_header_claiming_too_many_cells_is_refused_before_allocating() {
        // 100,000 × 100,000 cells: refused from the header alone, in every format
        for bytes in [
            b"P5 100000 100000 255\n".to_vec(),
            b"P2 100000 100000 255\n0 0 0".to_vec(),
            b"P5 99999999999999999999999 1 255\n".to_vec(),
        ] {
            match decode_image(&bytes) {
                Err(ImageProblem::TooLarge { .. }) => {}
                other => panic!("{other:?}"),
            }
        }
        let mut png = Vec::new();
        {
            let mut e = png::Encoder::new(&mut png, 1, 1);
            e.set_color(png::ColorType::Grayscale);
            let mut w = e.write_header().expect("header");
            w.write_image_data(&[0]).expect("data");
        }
        // the IHDR's width and height (bytes 16..24) rewritten, its CRC fixed
        png[16..20].copy_from_slice(&100_000u32.to_be_bytes());
        png[20..24].copy_from_slice(&100_000u32.to_be_bytes());
        let crc = crc32(&png[12..29]);
        png[29..33].copy_from_slice(&crc.to_be_bytes());
        let e = decode_image(&png).expect_err("refused");
        assert!(
            matches!(
                e,
                ImageProblem::TooLarge {
                    width: 100_000,
                    height: 100_000
                }
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("100000×100000"), "{e}");
        // a long bad token is quoted short
        let e = decode_image(format!("P5 {} 2 255\n", "x".repeat(10_000)).as_bytes())
            .expect_err("refused");
        assert!(e.to_string().len() < 100, "{e}");
    }

    /// CRC-32 of PNG chunks (ISO 3309).
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xffff_ffffu32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 == 1 {
                    (crc >> 1) ^ 0xedb8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    #[test]
    fn p5_with_comments_everywhere_in_the_header() {
        let bytes = b"P5#right after the magic\n# a line\n3 # mid\n#another\n 2\n255\n\x00\x7f\xff\x01\x02\x03";
        let image = decode_image(bytes).expect("decodes");
        assert_eq!(
            (image.width(), image.height(), image.max_value()),
            (3, 2, 255)
        );
        assert_eq!(grey(&image), [0, 127, 255, 1, 2, 3]);
    }

    #[test]
    fn p5_raster_starting_with_whitespace_bytes_is_not_skipped() {
        // 0x20 (space) and 0x0a (LF) are valid first pixels.
        let image = decode_image(b"P5 2 1 255\n\x20\x0a").expect("decodes");
        assert_eq!(grey(&image), [0x20, 0x0a]);
    }

    #[test]
    fn p2_without_final_newline_and_odd_whitespace() {
        let image =
            decode_image(b"P2\r\n2\t2\x0c 9\n0 9\n\n 4  # comment in data\n 5").expect("decodes");
        assert_eq!(image.max_value(), 9);
        assert_eq!(grey(&image), [0, 9, 4, 5]);
    }

    #[test]
    fn sixteen_bit_pgm_is_big_endian() {
        let image = decode_image(b"P5 2 1 65535\n\x01\x02\xff\xff").expect("decodes");
        assert_eq!(grey(&image), [0x0102, 0xffff]);
        let image = decode_image(b"P2 2 1 1000\n999 1000").expect("decodes");
        assert_eq!(grey(&image), [999, 1000]);
    }

    #[test]
    fn shade_is_mean_colour_over_max_value() {
        let image = decode_image(b"P2 2 1 4\n1 4").expect("decodes");
        assert_eq!(image.shade(0, 0), Some(0.25));
        assert_eq!(image.shade(1, 0), Some(1.0));
        assert_eq!(image.shade(2, 0), None);
        assert_eq!(image.pixel(0, 1), None);
    }

    #[test]
    fn errors_say_what_is_wrong() {
        let cases: [(&[u8], &str); 9] = [
            (
                b"P5 3 2 255\n\x00\x01",
                "truncated pixel data: expected 6 bytes, found 2",
            ),
            (b"P5 2 1 65535\n\x00\x01\x02", "expected 4 bytes, found 3"),
            (b"P2 2 2 255\n1 2 3", "expected 4 samples, found 3"),
            (b"P5 3 2 0\n", "maxval 0 is out of range"),
            (b"P5 3 2 70000\n", "maxval 70000 is out of range"),
            (b"P5 3", "height is missing"),
            (b"P5 3 x2 255\n", "height \"x2\" is not a decimal number"),
            (b"P2 1 1 10\n11", "sample 0 is 11, above maxval 10"),
            (b"GIF89a", "bad magic \"GIF89a\""),
        ];
        for (bytes, expected) in cases {
            let message = decode_image(bytes).expect_err("must fail").to_string();
            assert!(
                message.contains(expected),
                "expected {expected:?} in {message:?}"
            );
        }
        let message = decode_image(b"P6 1 1 255\n\0\0\0")
            .expect_err("P6")
            .to_string();
        assert!(message.contains("P6 is not supported"), "{message}");
        let message = decode_image(b"P5 0 3 255\n")
            .expect_err("empty")
            .to_string();
        assert!(message.contains("empty (0×3"), "{message}");
    }

    #[test]
    fn read_image_names_the_file() {
        let error = read_image(Path::new("/nonexistent/dir/map.pgm")).expect_err("missing");
        let message = error.to_string();
        assert!(
            message.starts_with("image /nonexistent/dir/map.pgm: cannot read the file"),
            "{message}"
        );
    }

    fn encode_png(
        width: u32,
        height: u32,
        color: png::ColorType,
        depth: png::BitDepth,
        data: &[u8],
        palette: Option<(&[u8], &[u8])>,
    ) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut out, width, height);
            encoder.set_color(color);
            encoder.set_depth(depth);
            if let Some((plte, trns)) = palette {
                encoder.set_palette(plte.to_vec());
                encoder.set_trns(trns.to_vec());
            }
            let mut writer = encoder.write_header().expect("header");
            writer.write_image_data(data).expect("data");
        }
        out
    }

    #[test]
    fn png_layouts_and_depths() {
        use png::{BitDepth, ColorType};
        let g8 = encode_png(2, 1, ColorType::Grayscale, BitDepth::Eight, &[0, 205], None);
        let image = decode_image(&g8).expect("grey 8");
        assert_eq!(
            (image.layout(), image.max_value(), image.samples()),
            (PixelLayout::Grey, 255, &[0, 205][..])
        );

        let g16 = encode_png(
            1,
            1,
            ColorType::Grayscale,
            BitDepth::Sixteen,
            &[0x12, 0x34],
            None,
        );
        let image = decode_image(&g16).expect("grey 16");
        assert_eq!((image.max_value(), image.samples()), (65535, &[0x1234][..]));

        let ga = encode_png(
            1,
            1,
            ColorType::GrayscaleAlpha,
            BitDepth::Eight,
            &[7, 128],
            None,
        );
        let image = decode_image(&ga).expect("grey alpha");
        assert_eq!(
            image.pixel(0, 0),
            Some(PixelSamples {
                colour_sum: 7,
                alpha: Some(128)
            })
        );

        let rgba = encode_png(
            1,
            2,
            ColorType::Rgba,
            BitDepth::Eight,
            &[1, 2, 3, 255, 10, 20, 30, 0],
            None,
        );
        let image = decode_image(&rgba).expect("rgba");
        assert_eq!(image.layout(), PixelLayout::Rgba);
        assert_eq!(
            image.pixel(0, 1),
            Some(PixelSamples {
                colour_sum: 60,
                alpha: Some(0)
            })
        );

        let rgb16 = encode_png(
            1,
            1,
            ColorType::Rgb,
            BitDepth::Sixteen,
            &[0, 1, 0, 2, 0, 3],
            None,
        );
        let image = decode_image(&rgb16).expect("rgb 16");
        assert_eq!(
            (image.layout(), image.samples()),
            (PixelLayout::Rgb, &[1, 2, 3][..])
        );

        // 2-bit palette with a transparent entry: expanded to RGBA, 8-bit.
        let plte = [0, 0, 0, 255, 255, 255, 100, 100, 100];
        let indexed = encode_png(
            3,
            1,
            ColorType::Indexed,
            BitDepth::Two,
            &[0b0001_1000],
            Some((&plte, &[255, 255, 0])),
        );
        let image = decode_image(&indexed).expect("palette");
        assert_eq!(image.layout(), PixelLayout::Rgba);
        assert_eq!(
            image.samples(),
            &[0, 0, 0, 255, 255, 255, 255, 255, 100, 100, 100, 0]
        );

        // 1-bit grey is widened to 8 bits
        let g1 = encode_png(
            2,
            1,
            ColorType::Grayscale,
            BitDepth::One,
            &[0b0100_0000],
            None,
        );
        let image = decode_image(&g1).expect("grey 1");
        assert_eq!((image.max_value(), image.samples()), (255, &[0, 255][..]));
    }

    #[test]
    fn truncated_png_is_an_error() {
        let g8 = encode_png(
            4,
            4,
            png::ColorType::Grayscale,
            png::BitDepth::Eight,
            &[9; 16],
            None,
        );
        let cut = g8.get(..g8.len() - 20).expect("long enough");
        let message = decode_image(cut).expect_err("truncated").to_string();
        assert!(message.starts_with("PNG: "), "{message}");
    }
}
