//! Reader for Nathan Sturtevant's MovingAI grid benchmark files
//! (<https://movingai.com/benchmarks/formats.html>): the `.map` grid and the `.scen` problem
//! list with optimal octile lengths.
//!
//! Map cells: `.` and `G` are passable terrain, `S` (swamp) is passable, `@` and `O` are out of
//! bounds, `T` (trees) and `W` (water) are not passable from ordinary terrain, so they count as
//! blocked here (the benchmark's own octile lengths treat them so). Rows are read top first,
//! `y = 0` the top row, as the scenario coordinates expect.

use thiserror::Error;

use super::octile::OctileGrid;

/// A file that is not a MovingAI map or scenario list, naming the line.
#[derive(Debug, Error, PartialEq)]
pub enum MovingAiError {
    #[error("line {line}: {message}")]
    Syntax { line: usize, message: String },
}

fn syntax(line: usize, message: impl Into<String>) -> MovingAiError {
    MovingAiError::Syntax {
        line,
        message: message.into(),
    }
}

/// Parses a `.map` file (`type octile`, `height`, `width`, `map`, then the rows).
pub fn parse_map(text: &str) -> Result<OctileGrid, MovingAiError> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end()));
    let (mut width, mut height) = (None, None);
    for (number, line) in lines.by_ref() {
        let mut words = line.split_whitespace();
        match (words.next(), words.next()) {
            (Some("type"), Some("octile")) => {}
            (Some("type"), kind) => {
                return Err(syntax(number, format!("unsupported map type {kind:?}")));
            }
            (Some("height"), Some(v)) => height = v.parse::<usize>().ok(),
            (Some("width"), Some(v)) => width = v.parse::<usize>().ok(),
            (Some("map"), None) => break,
            (None, _) => {}
            _ => return Err(syntax(number, format!("unexpected header line {line:?}"))),
        }
    }
    let (Some(width), Some(height)) = (width, height) else {
        return Err(syntax(0, "missing or invalid width/height before `map`"));
    };
    let mut passable = Vec::with_capacity(width * height);
    let mut rows = 0;
    for (number, line) in lines {
        if line.is_empty() && rows == height {
            continue;
        }
        if rows == height {
            return Err(syntax(number, "more rows than `height`"));
        }
        if line.chars().count() != width {
            return Err(syntax(number, format!("row is not {width} cells wide")));
        }
        for ch in line.chars() {
            passable.push(match ch {
                '.' | 'G' | 'S' => true,
                '@' | 'O' | 'T' | 'W' => false,
                other => return Err(syntax(number, format!("unknown cell {other:?}"))),
            });
        }
        rows += 1;
    }
    if rows != height {
        return Err(syntax(0, format!("{rows} rows, `height` says {height}")));
    }
    Ok(OctileGrid {
        width,
        height,
        passable,
    })
}

/// One problem of a `.scen` file.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub bucket: u32,
    pub map: String,
    pub map_width: usize,
    pub map_height: usize,
    /// `(x, y)`, `y = 0` the top row
    pub start: (usize, usize),
    pub goal: (usize, usize),
    /// the optimal octile length as printed (old files keep only 5–6 significant digits)
    pub optimal_length: f64,
}

/// Parses a `.scen` file: an optional `version` line, then one tab-separated problem per line
/// (`bucket map width height start_x start_y goal_x goal_y optimal_length`).
pub fn parse_scenarios(text: &str) -> Result<Vec<Scenario>, MovingAiError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let number = i + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with("version") {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        let [bucket, map, w, h, sx, sy, gx, gy, length] = fields[..] else {
            return Err(syntax(
                number,
                format!("expected 9 fields, found {}", fields.len()),
            ));
        };
        let int = |s: &str| {
            s.parse::<usize>()
                .map_err(|e| syntax(number, format!("{s:?}: {e}")))
        };
        out.push(Scenario {
            bucket: bucket
                .parse()
                .map_err(|e| syntax(number, format!("bucket {bucket:?}: {e}")))?,
            map: map.to_string(),
            map_width: int(w)?,
            map_height: int(h)?,
            start: (int(sx)?, int(sy)?),
            goal: (int(gx)?, int(gy)?),
            optimal_length: length
                .parse()
                .map_err(|e| syntax(number, format!("length {length:?}: {e}")))?,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `shared/maps/movingai_arena`, found from the main checkout (`agent/core` three levels
    /// below `/work`) or from a worktree one level deeper.
    fn arena_dir() -> std::path::PathBuf {
        let base = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        [
            "../../../shared/maps/movingai_arena",
            "../../../../shared/maps/movingai_arena",
        ]
        .iter()
        .map(|rel| base.join(rel))
        .find(|p| p.is_dir())
        .unwrap_or_else(|| base.join("../../../shared/maps/movingai_arena"))
    }

    #[test]
    fn parses_a_small_map_and_rejects_bad_cells() {
        let grid = parse_map("type octile\nheight 2\nwidth 3\nmap\n.@T\nGSW\n").expect("valid");
        assert_eq!(grid.passable, vec![true, false, false, true, true, false]);
        assert!(parse_map("type octile\nheight 1\nwidth 2\nmap\n.x\n").is_err());
        assert!(parse_map("type octile\nheight 2\nwidth 2\nmap\n..\n").is_err());
        assert!(parse_map("type tile\nheight 1\nwidth 1\nmap\n.\n").is_err());
    }

    #[test]
    fn parses_scenario_lines() {
        let s =
            parse_scenarios("version 1\n0\tmaps/dao/arena.map\t49\t49\t1\t13\t4\t12\t3.41421\n")
                .expect("valid");
        assert_eq!(s.len(), 1);
        assert_eq!((s[0].start, s[0].goal), ((1, 13), (4, 12)));
        assert!((s[0].optimal_length - 3.41421).abs() < 1e-12);
        assert!(parse_scenarios("0 a 1 1 0 0\n").is_err());
    }

    /// Every problem of `arena.map.scen` (160) to 1e-3: the scen prints 5–6 significant digits.
    #[test]
    fn reproduces_every_arena_optimal_length() {
        let dir = arena_dir();
        let map = std::fs::read_to_string(dir.join("arena.map")).expect("arena.map");
        let scen = std::fs::read_to_string(dir.join("arena.map.scen")).expect("arena.map.scen");
        let grid = parse_map(&map).expect("arena.map parses");
        let problems = parse_scenarios(&scen).expect("arena.map.scen parses");
        assert_eq!(problems.len(), 160);
        let mut worst = 0.0f64;
        for p in &problems {
            assert_eq!((p.map_width, p.map_height), (grid.width, grid.height));
            let field = grid.distance_field(p.goal);
            let start = grid.index(p.start.0, p.start.1).expect("start in the grid");
            let got = field[start];
            let error = (got - p.optimal_length).abs();
            worst = worst.max(error);
            assert!(
                error < 1e-3,
                "{:?} → {:?}: expected {}, got {got}",
                p.start,
                p.goal,
                p.optimal_length
            );
            // and the descent path walks exactly that length
            let path = grid.path(&field, p.start).expect("reachable");
            let walked: f64 = path
                .windows(2)
                .map(|w| {
                    if w[1].abs_diff(w[0]) == 1 || w[1].abs_diff(w[0]) == grid.width {
                        1.0
                    } else {
                        std::f64::consts::SQRT_2
                    }
                })
                .sum();
            assert!((walked - got).abs() < 1e-9);
        }
        assert!(worst < 1e-3, "worst error {worst}");
    }
}
