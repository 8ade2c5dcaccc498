//! Map loading (SPEC §4): the real maps of `shared/maps`, checked against an independent Python
//! count, and one synthetic file per quirk listed in `shared/maps/SOURCES.md`.

use std::path::{Path, PathBuf};
use std::process::Command;

use proptest::prelude::*;
use serde::Deserialize;
use wheelchair_core::Pose;
use wheelchair_core::map::map_server::load_map;
use wheelchair_core::map::{OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OCCUPANCY_UNKNOWN, OccupancyGrid};

use crate::shared_maps_dir;

/// (folder, YAML file, width, height, m/cell) as listed in SOURCES.md.
const REAL_MAPS: [(&str, &str, usize, usize, f64); 6] = [
    ("nav2_warehouse", "warehouse.yaml", 1006, 1674, 0.03),
    ("nav2_depot", "depot.yaml", 604, 307, 0.05),
    ("nav2_tb3_sandbox", "tb3_sandbox.yaml", 384, 384, 0.05),
    (
        "willow_garage",
        "willow-2010-02-18-0.10.yaml",
        566,
        608,
        0.10,
    ),
    ("yujin_ctrl_room", "ctrl_room.yaml", 544, 480, 0.05),
    ("aws_small_house", "map.yaml", 500, 500, 0.05),
];

fn real_map(folder: &str, yaml: &str) -> PathBuf {
    shared_maps_dir().join(folder).join(yaml)
}

fn load(path: &Path) -> OccupancyGrid {
    load_map(path).unwrap_or_else(|e| panic!("{e}"))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
struct Counts {
    width: usize,
    height: usize,
    free: usize,
    occupied: usize,
    unknown: usize,
    /// scale-mode values 1–99
    other: usize,
}

fn counts(grid: &OccupancyGrid) -> Counts {
    let mut c = Counts {
        width: grid.geometry.width,
        height: grid.geometry.height,
        ..Counts::default()
    };
    for &v in &grid.data {
        match v {
            OCCUPANCY_FREE => c.free += 1,
            OCCUPANCY_OCCUPIED => c.occupied += 1,
            OCCUPANCY_UNKNOWN => c.unknown += 1,
            _ => c.other += 1,
        }
    }
    c
}

/// Runs `tests/tools/map_counts.py` (Pillow + PyYAML); fails, never skips, when it cannot.
fn python_counts(yaml: &Path) -> Counts {
    const HINT: &str = "the map count reference needs python3 with Pillow and PyYAML: \
                        pip install pillow pyyaml";
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/tools/map_counts.py"
    );
    let output = Command::new("python3")
        .arg(script)
        .arg(yaml)
        .output()
        .unwrap_or_else(|e| panic!("cannot run python3 ({e}); {HINT}"));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "{script} {} failed ({}): {stderr}\n{HINT}",
        yaml.display(),
        output.status
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    // JSON is YAML, and serde_yaml_ng is already a dependency.
    serde_yaml_ng::from_str(&stdout)
        .unwrap_or_else(|e| panic!("cannot parse map_counts.py output {stdout:?}: {e}"))
}

#[test]
fn every_shared_map_loads_with_its_documented_size() {
    let mut listed: Vec<PathBuf> = REAL_MAPS.iter().map(|m| real_map(m.0, m.1)).collect();
    listed.sort();
    let mut found: Vec<PathBuf> = std::fs::read_dir(shared_maps_dir())
        .expect("read shared/maps")
        .flat_map(|folder| {
            std::fs::read_dir(folder.expect("entry").path())
                .into_iter()
                .flatten()
        })
        .map(|entry| entry.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    found.sort();
    assert_eq!(found, listed, "every shared map YAML is in REAL_MAPS");

    for (folder, yaml, width, height, resolution_m) in REAL_MAPS {
        let grid = load(&real_map(folder, yaml));
        let g = grid.geometry;
        assert_eq!(
            (g.width, g.height, g.resolution_m),
            (width, height, resolution_m),
            "{folder}: (width, height, resolution) actual vs expected"
        );
        assert_eq!(grid.data.len(), width * height, "{folder}");
    }
}

#[test]
fn real_map_cell_counts_match_the_python_reference() {
    let mut mismatches = Vec::new();
    for (folder, yaml, ..) in REAL_MAPS {
        let path = real_map(folder, yaml);
        let rust = counts(&load(&path));
        let python = python_counts(&path);
        if rust != python {
            mismatches.push(format!("{folder}:\n  rust   {rust:?}\n  python {python:?}"));
        }
    }
    assert!(mismatches.is_empty(), "{}", mismatches.join("\n"));
}

#[test]
fn real_map_origins_and_classes_match_sources_md() {
    let warehouse = load(&real_map("nav2_warehouse", "warehouse.yaml"));
    assert_eq!(warehouse.geometry.origin, Pose::new(-15.1, -25.0, 0.0));
    // depot: free_thresh 0.25 reads grey 205 as free, so nothing is unknown
    let depot = counts(&load(&real_map("nav2_depot", "depot.yaml")));
    assert_eq!(depot.unknown, 0, "{depot:?}");
    // tb3_sandbox and ctrl_room: about 94 % unknown padding
    for (folder, yaml) in [
        ("nav2_tb3_sandbox", "tb3_sandbox.yaml"),
        ("yujin_ctrl_room", "ctrl_room.yaml"),
    ] {
        let c = counts(&load(&real_map(folder, yaml)));
        let unknown_share = c.unknown as f64 / (c.width * c.height) as f64;
        assert!(
            (0.93..0.95).contains(&unknown_share),
            "{folder}: {unknown_share}"
        );
    }
}

/// SOURCES.md: willow_garage's smoothed walls fall between the thresholds, so under trinary
/// rules they read as unknown; `scale` mode shows them.
#[test]
fn willow_garage_walls_are_unknown_under_trinary_rules() {
    let trinary_path = real_map("willow_garage", "willow-2010-02-18-0.10.yaml");
    let trinary = load(&trinary_path);
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(&trinary_path).expect("read yaml");
    let image = trinary_path.with_extension("pgm");
    let scale_yaml = write(
        dir.path(),
        "willow_scale.yaml",
        format!(
            "{}\nimage: {}\nmode: scale\n",
            text.lines()
                .filter(|l| !l.starts_with("image:"))
                .collect::<Vec<_>>()
                .join("\n"),
            image.display()
        ),
    );
    let scale = load(&scale_yaml);
    let (rust, python) = (counts(&scale), python_counts(&scale_yaml));
    assert_eq!(rust, python, "willow in scale mode: rust vs python");
    let walls_in_scale = scale
        .data
        .iter()
        .filter(|&&v| (1..100).contains(&v))
        .count();
    let occupied_in_trinary = counts(&trinary).occupied;
    assert!(
        walls_in_scale > 10 * occupied_in_trinary,
        "scale-mode wall cells {walls_in_scale} vs trinary occupied {occupied_in_trinary}"
    );
    for (s, t) in scale.data.iter().zip(&trinary.data) {
        if (1..100).contains(s) {
            assert_eq!(
                *t, OCCUPANCY_UNKNOWN,
                "a cell between the thresholds is unknown"
            );
        }
    }
}

// ---- synthetic files, one per quirk --------------------------------------------------------

fn write(dir: &Path, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, contents).expect("write test file");
    path
}

fn yaml(image: &str, extra: &str) -> String {
    format!(
        "image: {image}\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n\
         occupied_thresh: 0.65\nfree_thresh: 0.196\n{extra}"
    )
}

/// Loads `image_bytes` as `name` under a YAML with `extra` keys appended.
fn load_synthetic(name: &str, image_bytes: &[u8], extra: &str) -> OccupancyGrid {
    let dir = tempfile::tempdir().expect("tempdir");
    write(dir.path(), name, image_bytes);
    load(&write(dir.path(), "map.yaml", yaml(name, extra)))
}

/// Grid rows top first, so they read like the image.
fn rows_top_first(grid: &OccupancyGrid) -> Vec<Vec<i8>> {
    grid.data
        .chunks(grid.geometry.width)
        .rev()
        .map(<[i8]>::to_vec)
        .collect()
}

#[test]
fn absolute_image_path_from_another_machine_falls_back_to_the_file_beside_the_yaml() {
    let dir = tempfile::tempdir().expect("tempdir");
    write(dir.path(), "office.pgm", b"P5 2 1 255\n\x00\xff");
    let yaml_path = write(
        dir.path(),
        "office.yaml",
        yaml("/home/someone/catkin_ws/maps/office.pgm", ""),
    );
    assert_eq!(load(&yaml_path).data, [OCCUPANCY_OCCUPIED, OCCUPANCY_FREE]);

    // An absolute path that exists is used as is.
    let elsewhere = tempfile::tempdir().expect("tempdir");
    let image = write(elsewhere.path(), "office.pgm", b"P5 2 1 255\n\xff\x00");
    let yaml_path = write(
        dir.path(),
        "abs.yaml",
        yaml(&image.display().to_string(), ""),
    );
    assert_eq!(load(&yaml_path).data, [OCCUPANCY_FREE, OCCUPANCY_OCCUPIED]);
}

#[test]
fn pgm_header_comments_are_skipped() {
    let grid = load_synthetic(
        "c.pgm",
        b"P5# after magic\n# CREATOR: map_saver.cpp 0.050 m/pix\n2 # w\n# between\n1\n255\n\x00\xff",
        "",
    );
    assert_eq!(grid.data, [OCCUPANCY_OCCUPIED, OCCUPANCY_FREE]);
}

#[test]
fn yaml_and_p2_without_final_newline() {
    let dir = tempfile::tempdir().expect("tempdir");
    write(dir.path(), "a.pgm", b"P2\n2 1\n255\n0 255");
    let text = yaml("a.pgm", "mode: trinary");
    assert!(!text.ends_with('\n'));
    let grid = load(&write(dir.path(), "map.yaml", text));
    assert_eq!(grid.data, [OCCUPANCY_OCCUPIED, OCCUPANCY_FREE]);
}

#[test]
fn sixteen_bit_pgm_uses_its_maxval() {
    // p = (65535 − v) / 65535: 0 → 1, 65535 → 0, 52685 (= 205·257) → 0.19608 (unknown),
    // 52700 → 0.19585 (free)
    let values: [u16; 4] = [0, 65535, 52685, 52700];
    let mut p5 = b"P5 4 1 65535\n".to_vec();
    p5.extend(values.iter().flat_map(|v| v.to_be_bytes()));
    let expected = [
        OCCUPANCY_OCCUPIED,
        OCCUPANCY_FREE,
        OCCUPANCY_UNKNOWN,
        OCCUPANCY_FREE,
    ];
    assert_eq!(load_synthetic("w.pgm", &p5, "").data, expected);
    let p2 = format!("P2 4 1 65535\n{}", values.map(|v| v.to_string()).join(" "));
    assert_eq!(load_synthetic("w2.pgm", p2.as_bytes(), "").data, expected);
    // maxval 1000: 196 / 1000 = 0.196 is not below free_thresh 0.196
    let grid = load_synthetic("m.pgm", b"P2 3 1 1000\n804 805 349", "");
    assert_eq!(
        grid.data,
        [OCCUPANCY_UNKNOWN, OCCUPANCY_FREE, OCCUPANCY_OCCUPIED]
    );
}

fn png_bytes(width: u32, height: u32, color: png::ColorType, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(color);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().expect("png header");
        writer.write_image_data(data).expect("png data");
    }
    out
}

#[test]
fn png_grey_and_rgba() {
    let grey = png_bytes(3, 1, png::ColorType::Grayscale, &[0, 205, 254]);
    assert_eq!(
        load_synthetic("g.png", &grey, "").data,
        [OCCUPANCY_OCCUPIED, OCCUPANCY_UNKNOWN, OCCUPANCY_FREE]
    );
    // RGBA: opaque black, opaque white, transparent white, opaque mid grey (mean of 0, 128, 255)
    let rgba = png_bytes(
        4,
        1,
        png::ColorType::Rgba,
        &[
            0, 0, 0, 255, 255, 255, 255, 255, 255, 255, 255, 0, 0, 128, 255, 255,
        ],
    );
    // trinary averages alpha in: transparent white p = 0.25 → unknown;
    // grey: p = (1020 − 638) / 1020 = 0.3745 → unknown
    assert_eq!(
        load_synthetic("c.png", &rgba, "").data,
        [
            OCCUPANCY_OCCUPIED,
            OCCUPANCY_FREE,
            OCCUPANCY_UNKNOWN,
            OCCUPANCY_UNKNOWN
        ]
    );
    // scale ignores alpha in the mean but makes translucent pixels unknown;
    // grey: p = (765 − 383) / 765 = 0.4993 → rint((0.4993 − 0.196) / 0.454 · 100) = 67
    assert_eq!(
        load_synthetic("c.png", &rgba, "mode: scale\n").data,
        [OCCUPANCY_OCCUPIED, OCCUPANCY_FREE, OCCUPANCY_UNKNOWN, 67]
    );
}

#[test]
fn negate_1_makes_white_occupied() {
    let image = b"P5 3 1 255\n\x00\xff\xcd";
    let plain = load_synthetic("n.pgm", image, "");
    let dir = tempfile::tempdir().expect("tempdir");
    write(dir.path(), "n.pgm", image);
    let negated = load(&write(
        dir.path(),
        "map.yaml",
        yaml("n.pgm", "").replace("negate: 0", "negate: 1"),
    ));
    assert_eq!(
        plain.data,
        [OCCUPANCY_OCCUPIED, OCCUPANCY_FREE, OCCUPANCY_UNKNOWN]
    );
    // p(205) with negate = 205/255 = 0.804 → occupied
    assert_eq!(
        negated.data,
        [OCCUPANCY_FREE, OCCUPANCY_OCCUPIED, OCCUPANCY_OCCUPIED]
    );
}

#[test]
fn origin_with_yaw_places_the_grid() {
    let dir = tempfile::tempdir().expect("tempdir");
    write(dir.path(), "r.pgm", b"P5 2 1 255\n\x00\xff");
    let text = yaml("r.pgm", "").replace("[0.0, 0.0, 0.0]", "[-1.5, 2.0, 1.5707963267948966]");
    let grid = load(&write(dir.path(), "map.yaml", text));
    let g = grid.geometry;
    assert_eq!(g.origin, Pose::new(-1.5, 2.0, std::f64::consts::FRAC_PI_2));
    // cell (1, 0) lies 0.075 m along the grid's x axis, which points along map +y
    let centre = g.cell_center(1, 0);
    assert!(
        (centre.x - (-1.5 - 0.025)).abs() < 1e-12 && (centre.y - (2.0 + 0.075)).abs() < 1e-12,
        "{centre:?}"
    );
    assert_eq!(grid.value_at(centre), Some(OCCUPANCY_FREE));
}

/// The alpha rules (trinary averages alpha in as a fourth channel, scale makes translucent
/// pixels unknown) agree with the Python reference on grey+alpha and RGBA PNGs.
#[test]
fn png_alpha_rules_match_the_python_reference() {
    let dir = tempfile::tempdir().expect("tempdir");
    let levels = [0u8, 64, 128, 205, 255];
    let grey_alpha: Vec<u8> = levels
        .iter()
        .flat_map(|&g| levels.iter().flat_map(move |&a| [g, a]))
        .collect();
    let rgba: Vec<u8> = levels
        .iter()
        .flat_map(|&g| levels.iter().flat_map(move |&a| [g, 255 - g, g / 2, a]))
        .collect();
    write(
        dir.path(),
        "la.png",
        png_bytes(5, 5, png::ColorType::GrayscaleAlpha, &grey_alpha),
    );
    write(
        dir.path(),
        "rgba.png",
        png_bytes(5, 5, png::ColorType::Rgba, &rgba),
    );
    for image in ["la.png", "rgba.png"] {
        for mode in ["trinary", "scale", "raw"] {
            let yaml_path = write(
                dir.path(),
                &format!("{image}.{mode}.yaml"),
                yaml(image, &format!("mode: {mode}\n")),
            );
            let (rust, python) = (counts(&load(&yaml_path)), python_counts(&yaml_path));
            assert_eq!(rust, python, "{image} in {mode} mode: rust vs python");
        }
    }
    // opaque black grey+alpha is occupied: p = (1020 − (3·0 + 255)) / 1020 = 0.75
    let opaque_black = png_bytes(1, 1, png::ColorType::GrayscaleAlpha, &[0, 255]);
    assert_eq!(
        load_synthetic("b.png", &opaque_black, "").data,
        [OCCUPANCY_OCCUPIED]
    );
}

/// Regression: grey 205 has p = 50/255 = 0.196078, above `free_thresh: 0.196` by 8e-5; comparing
/// against a threshold converted to a pixel value (0.196·255 = 49.98 → 50) would call it free.
#[test]
fn grey_205_with_free_thresh_0_196_is_unknown_not_free() {
    let grid = load_synthetic("u.pgm", b"P5 3 1 255\n\xcd\xce\xfe", "");
    assert_eq!(
        grid.data,
        [OCCUPANCY_UNKNOWN, OCCUPANCY_FREE, OCCUPANCY_FREE]
    );
}

#[test]
fn grey_exactly_on_a_threshold_is_neither_free_nor_occupied() {
    // free_thresh 0.2 = p(204) = 51/255 exactly; occupied_thresh 0.8 = p(51) exactly
    let dir = tempfile::tempdir().expect("tempdir");
    write(dir.path(), "t.pgm", b"P2 3 2 255\n203 204 205\n50 51 52\n");
    let text = yaml("t.pgm", "")
        .replace("free_thresh: 0.196", "free_thresh: 0.2")
        .replace("occupied_thresh: 0.65", "occupied_thresh: 0.8");
    let grid = load(&write(dir.path(), "map.yaml", text));
    assert_eq!(
        rows_top_first(&grid),
        [
            [OCCUPANCY_UNKNOWN, OCCUPANCY_UNKNOWN, OCCUPANCY_FREE],
            [OCCUPANCY_OCCUPIED, OCCUPANCY_UNKNOWN, OCCUPANCY_UNKNOWN],
        ]
    );
}

// ---- error messages --------------------------------------------------------------------------

fn load_error(dir: &Path, yaml_text: &str) -> String {
    let path = write(dir, "broken.yaml", yaml_text);
    load_map(&path).expect_err("must fail").to_string()
}

fn assert_mentions(message: &str, parts: &[&str]) {
    for part in parts {
        assert!(message.contains(part), "expected {part:?} in {message:?}");
    }
}

#[test]
fn errors_name_the_file_and_the_problem() {
    let dir = tempfile::tempdir().expect("tempdir");
    let yaml_path = dir.path().join("broken.yaml").display().to_string();
    let image_path = dir.path().join("gone.pgm").display().to_string();

    let message = load_error(dir.path(), &yaml("gone.pgm", ""));
    assert_mentions(&message, &[&yaml_path, "image file not found", &image_path]);

    let message = load_error(dir.path(), &yaml("/elsewhere/gone.pgm", ""));
    assert_mentions(&message, &["/elsewhere/gone.pgm, then ", &image_path]);

    let message = load_error(
        dir.path(),
        &yaml("gone.pgm", "").replace("free_thresh: 0.196\n", ""),
    );
    assert_mentions(
        &message,
        &[&yaml_path, "missing required key `free_thresh`"],
    );

    let message = load_error(
        dir.path(),
        &yaml("gone.pgm", "").replace("resolution: 0.05", "resolution: -0.05"),
    );
    assert_mentions(
        &message,
        &[&yaml_path, "`resolution` must be a positive", "-0.05"],
    );

    write(dir.path(), "cut.pgm", b"P5\n4 4\n255\n\x00\x00\x00");
    let message = load_error(dir.path(), &yaml("cut.pgm", ""));
    let cut_path = dir.path().join("cut.pgm").display().to_string();
    assert_mentions(
        &message,
        &[
            &yaml_path,
            &cut_path,
            "truncated pixel data: expected 16 bytes, found 3",
        ],
    );

    let missing_yaml = dir.path().join("nope.yaml");
    let message = load_map(&missing_yaml)
        .expect_err("missing yaml")
        .to_string();
    assert_mentions(
        &message,
        &[
            &missing_yaml.display().to_string(),
            "cannot read the map YAML",
        ],
    );
}

// ---- property: the three encodings of one image load to the same grid ------------------------

fn encodings(width: usize, height: usize, sixteen_bit: bool, values: &[u16]) -> [Vec<u8>; 3] {
    let maxval = if sixteen_bit { 65535 } else { 255 };
    let header = format!("P5\n# random\n{width} {height}\n{maxval}\n");
    let mut p5 = header.into_bytes();
    let mut png_data = Vec::new();
    for &v in values {
        if sixteen_bit {
            p5.extend(v.to_be_bytes());
            png_data.extend(v.to_be_bytes());
        } else {
            let byte = u8::try_from(v).expect("8-bit value");
            p5.push(byte);
            png_data.push(byte);
        }
    }
    let mut p2 = format!("P2 {width} #w\n{height} {maxval}");
    for (i, v) in values.iter().enumerate() {
        p2.push(if i % width == 0 { '\n' } else { ' ' });
        p2.push_str(&v.to_string());
    }
    let mut png_bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut png_bytes, width as u32, height as u32);
        encoder.set_color(png::ColorType::Grayscale);
        encoder.set_depth(if sixteen_bit {
            png::BitDepth::Sixteen
        } else {
            png::BitDepth::Eight
        });
        let mut writer = encoder.write_header().expect("png header");
        writer.write_image_data(&png_data).expect("png data");
    }
    [p2.into_bytes(), p5, png_bytes]
}

fn image_strategy() -> impl Strategy<Value = (usize, usize, bool, Vec<u16>)> {
    (1usize..7, 1usize..7, any::<bool>()).prop_flat_map(|(w, h, sixteen_bit)| {
        let max = if sixteen_bit { u16::MAX } else { 255 };
        // Bias towards the interesting grey levels around the thresholds.
        let value = prop_oneof![
            0..=max,
            Just(max),
            Just(0),
            (195u16..=215).prop_map(move |v| if sixteen_bit { v * 257 } else { v }),
        ];
        (
            Just(w),
            Just(h),
            Just(sixteen_bit),
            proptest::collection::vec(value, w * h),
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn p2_p5_and_png_of_one_image_load_to_the_same_grid(
        (width, height, sixteen_bit, values) in image_strategy(),
        mode in prop_oneof![Just("trinary"), Just("scale"), Just("raw")],
        negate in any::<bool>(),
    ) {
        let dir = tempfile::tempdir().expect("tempdir");
        let [p2, p5, png] = encodings(width, height, sixteen_bit, &values);
        let extra = format!("mode: {mode}\n");
        let mut grids = Vec::new();
        for (name, bytes) in [("a.pgm", p2), ("b.pgm", p5), ("c.png", png)] {
            write(dir.path(), name, bytes);
            let text = yaml(name, &extra).replace("negate: 0", if negate { "negate: 1" } else { "negate: 0" });
            let yaml_path = write(dir.path(), &format!("{name}.yaml"), text);
            grids.push(load_map(&yaml_path).map_err(|e| TestCaseError::fail(e.to_string()))?);
        }
        prop_assert_eq!(&grids[0], &grids[1], "P2 vs P5");
        prop_assert_eq!(&grids[1], &grids[2], "P5 vs PNG");
        // and the flip: image (x, 0) is grid row height − 1
        let g = &grids[0];
        for (x, &v) in values.iter().take(width).enumerate() {
            let cell = g.get(x, height - 1).expect("in grid");
            if mode == "trinary" && !negate {
                let max = if sixteen_bit { 65535.0 } else { 255.0 };
                let p = (max - f64::from(v)) / max;
                let expected = if p > 0.65 { 100 } else if p < 0.196 { 0 } else { -1 };
                prop_assert_eq!(cell, expected, "pixel ({}, 0) = {}", x, v);
            }
        }
    }
}
