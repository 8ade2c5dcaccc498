//! Loader for ROS map_server maps: a YAML file naming a PGM or PNG image.
//!
//! The rules follow Nav2's `nav2_map_server/src/map_io.cpp` (`loadMapYaml` and
//! `loadMapFromFile`, ros-navigation/navigation2 @ 000b462) and, where Nav2 leaves a detail to
//! ImageMagick, ROS 1's `map_server/src/image_loader.cpp`:
//!
//! - keys `image`, `resolution`, `origin` (three numbers), `negate` (an integer, non-zero = true,
//!   or a boolean), `occupied_thresh` and `free_thresh` are required; `mode` (`trinary`,
//!   `scale` or `raw`, any letter case) defaults to `trinary`; other keys are ignored;
//! - a relative `image` is relative to the YAML file's folder. An absolute `image` that does not
//!   exist (a path from the machine that saved the map) falls back to the file of the same name
//!   beside the YAML — our addition, Nav2 fails there;
//! - the grey level of a pixel is the mean of its colour samples (R, G, B for colour images);
//!   a grey sample counts as R = G = B, as ImageMagick reads it for Nav2. In `trinary` mode an
//!   alpha channel, where present, is averaged in as a fourth sample (opaque = white), as Nav2
//!   does "to preserve existing behavior", so grey+alpha weighs alpha 1/4, not 1/2;
//! - the occupancy probability is `p = (max − mean) / max` (`p = mean / max` with `negate`), with
//!   `max` = 255 for 8-bit images — ROS 1's `occ = (255 − color_avg) / 255.0`. It is computed
//!   from integers with one rounding, so a grey level exactly on a threshold compares as
//!   equal (Nav2's `1.0 − shade` can land one ulp either side of such ties, depending on the
//!   ImageMagick build);
//! - `trinary`: `occupied_thresh < p` → 100, else `p < free_thresh` → 0, else −1;
//! - `scale`: a pixel that is not fully opaque → −1; otherwise as trinary, except that
//!   probabilities between the thresholds map to `rint((p − free) / (occupied − free) · 100)`
//!   (ties to even, like `std::rint`);
//! - `raw`: `round(shade · 255)` (ties away from zero, like `std::round`) if it is in 0..=100,
//!   else −1, where shade is the mean colour over `max`; `negate` and alpha are ignored, as in
//!   Nav2;
//! - image row 0 is the top of the map, grid row 0 the bottom: rows are flipped.
//!
//! Beyond Nav2 (which does not check them on load) we reject a resolution that is not a
//! positive finite number, thresholds outside `[0, 1]` or with `free_thresh >= occupied_thresh`
//! (Nav2's map saver rejects the same), and a non-finite origin.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use thiserror::Error;

use super::image::{ImageError, MapImage, PixelLayout, pixel_samples, read_image};
use super::{GridGeometry, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OCCUPANCY_UNKNOWN, OccupancyGrid};
use crate::geometry::Pose;

/// A map file that could not be loaded; every variant names the file (YAML or image) and the
/// problem.
#[derive(Debug, Error)]
pub enum MapError {
    /// The YAML file could not be read.
    #[error("{}: cannot read the map YAML: {error}", path.display())]
    ReadYaml {
        /// the YAML file
        path: PathBuf,
        /// why
        error: std::io::Error,
    },
    /// The YAML is malformed or a key has the wrong type.
    #[error("{}: invalid map YAML: {error}", path.display())]
    ParseYaml {
        /// the YAML file
        path: PathBuf,
        /// the parser's message, with line and column
        error: serde_yaml_ng::Error,
    },
    /// A required key is absent (or null).
    #[error("{}: missing required key `{key}`", path.display())]
    MissingKey {
        /// the YAML file
        path: PathBuf,
        /// the key
        key: &'static str,
    },
    /// A key has a value outside its allowed range.
    #[error("{}: `{key}` {problem}", path.display())]
    InvalidValue {
        /// the YAML file
        path: PathBuf,
        /// the key
        key: &'static str,
        /// what is wrong, with the value found
        problem: String,
    },
    /// The image named by the YAML does not exist.
    #[error("{}: image file not found (looked for {})", yaml_path.display(), list_paths(tried))]
    ImageNotFound {
        /// the YAML file
        yaml_path: PathBuf,
        /// every path looked at, in order
        tried: Vec<PathBuf>,
    },
    /// The image exists but could not be read or decoded.
    #[error("{}: {image}", yaml_path.display())]
    Image {
        /// the YAML file
        yaml_path: PathBuf,
        /// the image file and its problem
        image: ImageError,
    },
}

fn list_paths(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", then ")
}

/// How shades become cell values: the YAML's `mode` key (Nav2's `MapMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MapMode {
    /// occupied (100), free (0) or unknown (−1)
    #[default]
    Trinary,
    /// like trinary, but probabilities between the thresholds scale to 0–100, and pixels that
    /// are not fully opaque are unknown
    Scale,
    /// the pixel value itself when it is 0–100, else unknown
    Raw,
}

/// The contents of a map YAML file, checked: resolution positive and finite, thresholds in
/// `[0, 1]` with `free_thresh < occupied_thresh`, origin finite.
#[derive(Debug, Clone, PartialEq)]
pub struct MapMetadata {
    image_path: PathBuf,
    image_path_as_written: PathBuf,
    resolution_m: f64,
    origin: Pose,
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
    mode: MapMode,
}

/// The keys of a map YAML as written. Not `deny_unknown_fields`: map_server ignores keys it
/// does not know, and real files carry some (e.g. `elevation_image`, `min_height`).
#[derive(Debug, Deserialize)]
struct RawMapYaml {
    image: Option<String>,
    resolution: Option<f64>,
    origin: Option<Vec<f64>>,
    negate: Option<RawNegate>,
    occupied_thresh: Option<f64>,
    free_thresh: Option<f64>,
    mode: Option<String>,
}

/// `negate: 0` / `1` (Nav2 reads an int first, any non-zero is true) or `true` / `false`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawNegate {
    Int(i64),
    Bool(bool),
}

impl MapMetadata {
    /// Parses and checks the text of a map YAML; `yaml_path` names it in errors and anchors a
    /// relative `image` path. Touches no files.
    pub fn parse(yaml_text: &str, yaml_path: &Path) -> Result<Self, MapError> {
        let path = || yaml_path.to_path_buf();
        let raw: RawMapYaml =
            serde_yaml_ng::from_str(yaml_text).map_err(|error| MapError::ParseYaml {
                path: path(),
                error,
            })?;
        let missing = |key| MapError::MissingKey { path: path(), key };
        let invalid = |key, problem: String| MapError::InvalidValue {
            path: path(),
            key,
            problem,
        };

        let image = raw.image.ok_or_else(|| missing("image"))?;
        if image.is_empty() {
            return Err(invalid("image", "is empty".into()));
        }
        let image_path_as_written = PathBuf::from(&image);
        let image_path = if image_path_as_written.is_absolute() {
            image_path_as_written.clone()
        } else {
            yaml_folder(yaml_path).join(&image_path_as_written)
        };

        let resolution_m = raw.resolution.ok_or_else(|| missing("resolution"))?;
        if !(resolution_m.is_finite() && resolution_m > 0.0) {
            return Err(invalid(
                "resolution",
                format!("must be a positive number of metres per cell, found {resolution_m}"),
            ));
        }

        let origin = raw.origin.ok_or_else(|| missing("origin"))?;
        let origin = match origin.as_slice() {
            &[x, y, yaw] if x.is_finite() && y.is_finite() && yaw.is_finite() => {
                Pose::new(x, y, yaw)
            }
            &[_, _, _] => {
                return Err(invalid(
                    "origin",
                    format!("must hold finite numbers, found {origin:?}"),
                ));
            }
            other => {
                return Err(invalid(
                    "origin",
                    format!(
                        "must have 3 elements [x, y, yaw], found {}: {other:?}",
                        other.len()
                    ),
                ));
            }
        };

        let negate = match raw.negate.ok_or_else(|| missing("negate"))? {
            RawNegate::Int(n) => n != 0,
            RawNegate::Bool(b) => b,
        };

        let occupied_thresh = raw
            .occupied_thresh
            .ok_or_else(|| missing("occupied_thresh"))?;
        let free_thresh = raw.free_thresh.ok_or_else(|| missing("free_thresh"))?;
        for (key, value) in [
            ("occupied_thresh", occupied_thresh),
            ("free_thresh", free_thresh),
        ] {
            if !(0.0..=1.0).contains(&value) {
                return Err(invalid(
                    key,
                    format!("must be a probability in [0, 1], found {value}"),
                ));
            }
        }
        if free_thresh >= occupied_thresh {
            return Err(invalid(
                "free_thresh",
                format!("({free_thresh}) must be smaller than occupied_thresh ({occupied_thresh})"),
            ));
        }

        let mode = match raw.mode {
            None => MapMode::Trinary,
            Some(name) => match name.to_ascii_lowercase().as_str() {
                "trinary" => MapMode::Trinary,
                "scale" => MapMode::Scale,
                "raw" => MapMode::Raw,
                _ => {
                    return Err(invalid(
                        "mode",
                        format!("must be trinary, scale or raw, found {name:?}"),
                    ));
                }
            },
        };

        Ok(Self {
            image_path,
            image_path_as_written,
            resolution_m,
            origin,
            negate,
            occupied_thresh,
            free_thresh,
            mode,
        })
    }

    /// The image path as Nav2 resolves it (a relative path joined to the YAML's folder). See
    /// [`load_map`] for the fallback when it does not exist.
    pub fn image_path(&self) -> &Path {
        &self.image_path
    }

    /// Edge length of one cell, metres.
    pub fn resolution_m(&self) -> f64 {
        self.resolution_m
    }

    /// Pose of the lower-left corner of the map (cell (0, 0)) in the map frame.
    pub fn origin(&self) -> Pose {
        self.origin
    }

    /// Whether dark pixels are free and light ones occupied.
    pub fn negate(&self) -> bool {
        self.negate
    }

    /// Probability above which a cell is occupied.
    pub fn occupied_thresh(&self) -> f64 {
        self.occupied_thresh
    }

    /// Probability below which a cell is free.
    pub fn free_thresh(&self) -> f64 {
        self.free_thresh
    }

    /// How shades become cell values.
    pub fn mode(&self) -> MapMode {
        self.mode
    }

    /// The paths to try for the image, in order: the resolved path, then — for an absolute
    /// path — the file of the same name beside the YAML.
    fn image_candidates(&self, yaml_path: &Path) -> Vec<PathBuf> {
        let mut candidates = vec![self.image_path.clone()];
        if self.image_path_as_written.is_absolute()
            && let Some(name) = self.image_path_as_written.file_name()
        {
            let beside = yaml_folder(yaml_path).join(name);
            if beside != self.image_path {
                candidates.push(beside);
            }
        }
        candidates
    }

    /// The occupancy grid of an image under these rules (see the module docs).
    pub fn occupancy_grid(&self, image: &MapImage) -> OccupancyGrid {
        let geometry = GridGeometry {
            width: image.width(),
            height: image.height(),
            resolution_m: self.resolution_m,
            origin: self.origin,
        };
        let rules = CellRules::new(self, image);
        let channels = image.layout().channel_count();
        let mut data = vec![OCCUPANCY_UNKNOWN; geometry.cell_count()];
        // Image row 0 (top) becomes the last grid row.
        for (grid_row, image_row) in data
            .chunks_exact_mut(geometry.width)
            .rev()
            .zip(image.rows())
        {
            for (cell, pixel) in grid_row.iter_mut().zip(image_row.chunks_exact(channels)) {
                *cell = rules.cell_value(pixel);
            }
        }
        OccupancyGrid { geometry, data }
    }
}

/// The YAML's folder, `.` for a bare file name.
fn yaml_folder(yaml_path: &Path) -> &Path {
    match yaml_path.parent() {
        Some(folder) if !folder.as_os_str().is_empty() => folder,
        _ => Path::new("."),
    }
}

/// map_server's per-pixel rules, with the image-wide constants worked out once.
struct CellRules {
    mode: MapMode,
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
    layout: PixelLayout,
    max_value: u32,
}

impl CellRules {
    fn new(metadata: &MapMetadata, image: &MapImage) -> Self {
        Self {
            mode: metadata.mode,
            negate: metadata.negate,
            occupied_thresh: metadata.occupied_thresh,
            free_thresh: metadata.free_thresh,
            layout: image.layout(),
            max_value: u32::from(image.max_value()),
        }
    }

    /// The cell value of one pixel's samples (colour channels, then alpha if any).
    fn cell_value(&self, samples: &[u16]) -> i8 {
        let pixel = pixel_samples(samples, self.layout);
        // Nav2 always averages red, green and blue; a grey sample stands for all three.
        let rgb_sum = if self.layout.colour_channel_count() == 1 {
            3 * pixel.colour_sum
        } else {
            pixel.colour_sum
        };
        let rgb_full = 3 * self.max_value;
        let alpha = pixel.alpha.map(u32::from);
        match self.mode {
            MapMode::Trinary => {
                // Nav2 averages alpha in as a fourth channel in trinary mode.
                let (sum, full) = match alpha {
                    Some(a) => (rgb_sum + a, rgb_full + self.max_value),
                    None => (rgb_sum, rgb_full),
                };
                let p = self.probability(sum, full);
                if self.occupied_thresh < p {
                    OCCUPANCY_OCCUPIED
                } else if p < self.free_thresh {
                    OCCUPANCY_FREE
                } else {
                    OCCUPANCY_UNKNOWN
                }
            }
            MapMode::Scale => {
                if alpha.is_some_and(|a| a != self.max_value) {
                    return OCCUPANCY_UNKNOWN;
                }
                let p = self.probability(rgb_sum, rgb_full);
                if self.occupied_thresh < p {
                    OCCUPANCY_OCCUPIED
                } else if p < self.free_thresh {
                    OCCUPANCY_FREE
                } else {
                    let ratio = (p - self.free_thresh) / (self.occupied_thresh - self.free_thresh);
                    // free ≤ p ≤ occupied, so this is in 0..=100.
                    (ratio * 100.0).round_ties_even().clamp(0.0, 100.0) as i8
                }
            }
            MapMode::Raw => {
                let value = (f64::from(rgb_sum) / f64::from(rgb_full) * 255.0).round();
                if (0.0..=100.0).contains(&value) {
                    value as i8
                } else {
                    OCCUPANCY_UNKNOWN
                }
            }
        }
    }

    /// Occupancy probability of a mean shade `sum / full`: `(full − sum) / full`, or
    /// `sum / full` with `negate`; one rounding, so ties with a threshold compare equal.
    fn probability(&self, sum: u32, full: u32) -> f64 {
        let occupied_part = if self.negate {
            sum
        } else {
            full.saturating_sub(sum)
        };
        f64::from(occupied_part) / f64::from(full)
    }
}

/// Loads a map_server YAML file and the image it names (see the module docs for the rules).
pub fn load_map(yaml_path: &Path) -> Result<OccupancyGrid, MapError> {
    let text = std::fs::read_to_string(yaml_path).map_err(|error| MapError::ReadYaml {
        path: yaml_path.to_path_buf(),
        error,
    })?;
    let metadata = MapMetadata::parse(&text, yaml_path)?;
    let candidates = metadata.image_candidates(yaml_path);
    let image_path =
        candidates
            .iter()
            .find(|p| p.is_file())
            .ok_or_else(|| MapError::ImageNotFound {
                yaml_path: yaml_path.to_path_buf(),
                tried: candidates.clone(),
            })?;
    let image = read_image(image_path).map_err(|image| MapError::Image {
        yaml_path: yaml_path.to_path_buf(),
        image,
    })?;
    Ok(metadata.occupancy_grid(&image))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::image::decode_image;

    const BASE: &str = "image: m.pgm\nresolution: 0.05\norigin: [1.5, -2, 0.25]\nnegate: 0\n\
                        occupied_thresh: 0.65\nfree_thresh: 0.196\n";

    fn parse(text: &str) -> Result<MapMetadata, MapError> {
        MapMetadata::parse(text, Path::new("/maps/site/m.yaml"))
    }

    fn cells(yaml: &str, greys: &[u16]) -> Vec<i8> {
        let meta = parse(yaml).expect("valid yaml");
        let image = MapImage::new(greys.len(), 1, 255, PixelLayout::Grey, greys.to_vec())
            .expect("valid image");
        meta.occupancy_grid(&image).data
    }

    #[test]
    fn parses_the_keys() {
        let meta = parse(BASE).expect("parses");
        assert_eq!(meta.image_path(), Path::new("/maps/site/m.pgm"));
        assert_eq!(meta.origin(), Pose::new(1.5, -2.0, 0.25));
        assert_eq!(meta.mode(), MapMode::Trinary);
        assert!(!meta.negate());
        assert_eq!(
            (
                meta.resolution_m(),
                meta.occupied_thresh(),
                meta.free_thresh()
            ),
            (0.05, 0.65, 0.196)
        );
    }

    #[test]
    fn negate_mode_and_extra_keys() {
        for (line, negate) in [
            ("negate: 1", true),
            ("negate: true", true),
            ("negate: false", false),
            ("negate: 2", true),
        ] {
            let text = BASE.replace("negate: 0", line) + "mode: Scale\nelevation_image: e.pgm\n";
            let meta = parse(&text).expect("parses");
            assert_eq!(
                (meta.negate(), meta.mode()),
                (negate, MapMode::Scale),
                "{line}"
            );
        }
        let meta = parse(&(BASE.to_owned() + "mode: raw")).expect("parses");
        assert_eq!(meta.mode(), MapMode::Raw);
    }

    #[test]
    fn rejects_bad_values_naming_file_and_key() {
        let cases = [
            (
                BASE.replace("resolution: 0.05", "resolution: 0"),
                "`resolution` must be a positive",
            ),
            (
                BASE.replace("resolution: 0.05", "resolution: .nan"),
                "`resolution` must be a positive",
            ),
            (
                BASE.replace("free_thresh: 0.196", "free_thresh: 0.7"),
                "`free_thresh` (0.7) must be smaller",
            ),
            (
                BASE.replace("occupied_thresh: 0.65", "occupied_thresh: 1.5"),
                "`occupied_thresh` must be a probability",
            ),
            (
                BASE.replace("[1.5, -2, 0.25]", "[1.5, -2]"),
                "`origin` must have 3 elements",
            ),
            (
                BASE.replace("[1.5, -2, 0.25]", "[1.5, .inf, 0]"),
                "`origin` must hold finite",
            ),
            (
                BASE.to_owned() + "mode: fancy",
                "`mode` must be trinary, scale or raw",
            ),
            (
                BASE.replace("image: m.pgm", "image: ''"),
                "`image` is empty",
            ),
            (
                BASE.replace("negate: 0\n", ""),
                "missing required key `negate`",
            ),
            (
                BASE.replace("resolution: 0.05", "resolution: fine"),
                "invalid map YAML: resolution",
            ),
        ];
        for (text, expected) in cases {
            let message = parse(&text).expect_err(expected).to_string();
            assert!(
                message.starts_with("/maps/site/m.yaml: ") && message.contains(expected),
                "expected {expected:?} in {message:?}"
            );
        }
    }

    #[test]
    fn trinary_thresholds_compare_probabilities() {
        // p(205) = 50/255 = 0.19608 > 0.196 → unknown; p(206) = 49/255 = 0.19216 → free.
        // p(89) = 166/255 = 0.651 > 0.65 → occupied; p(90) = 165/255 = 0.647 → unknown.
        assert_eq!(
            cells(BASE, &[205, 206, 89, 90, 0, 255]),
            [-1, 0, 100, -1, 100, 0]
        );
    }

    #[test]
    fn a_probability_exactly_on_a_threshold_is_unknown() {
        // p(204) = 51/255 = 0.2 exactly; p(51) = 204/255 = 0.8 exactly.
        let text = BASE
            .replace("free_thresh: 0.196", "free_thresh: 0.2")
            .replace("occupied_thresh: 0.65", "occupied_thresh: 0.8");
        assert_eq!(
            cells(&text, &[204, 205, 203, 51, 50, 52]),
            [-1, 0, -1, -1, 100, -1]
        );
    }

    #[test]
    fn negate_swaps_dark_and_light() {
        let text = BASE.replace("negate: 0", "negate: 1");
        assert_eq!(cells(&text, &[0, 255, 50, 49]), [0, 100, -1, 0]);
    }

    #[test]
    fn scale_mode_interpolates_between_thresholds() {
        let text = BASE.to_owned() + "mode: scale\n";
        // p(128) = 127/255 = 0.498 → (0.498 − 0.196) / 0.454 · 100 = 66.5 → 67
        let expected_mid =
            ((127.0 / 255.0 - 0.196) / (0.65 - 0.196) * 100.0_f64).round_ties_even() as i8;
        assert_eq!(cells(&text, &[0, 255, 205, 128]), [100, 0, 0, expected_mid]);
        assert_eq!(expected_mid, 67);
    }

    #[test]
    fn scale_mode_makes_translucent_pixels_unknown_and_trinary_averages_alpha() {
        let scale = parse(&(BASE.to_owned() + "mode: scale\n")).expect("parses");
        let trinary = parse(BASE).expect("parses");
        // grey+alpha: white opaque, white transparent, black half-transparent, black opaque
        let image = MapImage::new(
            4,
            1,
            255,
            PixelLayout::GreyAlpha,
            vec![255, 255, 255, 0, 0, 128, 0, 255],
        )
        .expect("image");
        assert_eq!(scale.occupancy_grid(&image).data, [0, -1, -1, 100]);
        // trinary: p = (1020 − (3g + a)) / 1020 → 0, 0.25 (unknown), 0.875, 0.75 (occupied);
        // averaging grey and alpha as two channels would make opaque black p = 0.5, unknown
        assert_eq!(trinary.occupancy_grid(&image).data, [0, -1, 100, 100]);
    }

    #[test]
    fn raw_mode_keeps_values_up_to_100() {
        let text = BASE.replace("negate: 0", "negate: 1") + "mode: raw\n";
        assert_eq!(cells(&text, &[0, 37, 100, 101, 255]), [0, 37, 100, -1, -1]);
    }

    #[test]
    fn rgb_pixels_use_the_mean_of_their_channels() {
        let meta = parse(BASE).expect("parses");
        // mean 205 exactly (unknown), mean 205.33 (p = 0.1948, free)
        let image = MapImage::new(
            2,
            1,
            255,
            PixelLayout::Rgb,
            vec![200, 205, 210, 206, 205, 205],
        )
        .expect("image");
        assert_eq!(meta.occupancy_grid(&image).data, [-1, 0]);
    }

    #[test]
    fn image_row_zero_is_the_top_of_the_grid() {
        let meta = parse(BASE).expect("parses");
        let image = decode_image(b"P2 2 3 255\n0 0\n255 255\n205 0").expect("image");
        let grid = meta.occupancy_grid(&image);
        assert_eq!(grid.data, [-1, 100, 0, 0, 100, 100]);
        assert_eq!(grid.get(0, 2), Some(100)); // image (0, 0)
        assert_eq!(grid.get(0, 0), Some(-1)); // image (0, 2)
    }

    #[test]
    fn absolute_image_path_falls_back_to_the_name_beside_the_yaml() {
        let meta = parse(&BASE.replace("image: m.pgm", "image: /home/someone/maps/m.pgm"))
            .expect("parses");
        assert_eq!(
            meta.image_candidates(Path::new("/maps/site/m.yaml")),
            [
                PathBuf::from("/home/someone/maps/m.pgm"),
                PathBuf::from("/maps/site/m.pgm")
            ]
        );
        let meta = MapMetadata::parse(BASE, Path::new("m.yaml")).expect("parses");
        assert_eq!(
            meta.image_candidates(Path::new("m.yaml")),
            [PathBuf::from("./m.pgm")]
        );
    }
}
