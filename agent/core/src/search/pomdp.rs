//! The search POMDP's next pose (SPEC §15, thesis §5.7): states are the reachable cells of a
//! lattice × headings, the reward of a state is the detector's expected detection from it
//! under the current belief, value iteration over the states with travel costs gives each
//! state's value, and the next pose is the state of greatest value discounted by the planner's
//! travel cost from the chair.
//!
//! **States.** The map is cut into squares of `search.spacing_m`; each square that holds a cell
//! the chair's centre may occupy (passable for the planner, [`CostWeights`]) and can reach
//! gives one position, at its cheapest such cell (ties: nearest the square's centre), times
//! `search.orientations` headings. Placing the position at a passable cell of its square rather
//! than at the square's centre is what keeps a narrow corridor's states: in a corridor of width
//! `w` the cells the chair's centre may occupy form a band of width `w − 2 r` (`r` the padded
//! footprint's inscribed radius, 0.29 m by default: 0.42 m in a 1 m corridor), and a lattice of
//! centres would have to be finer than that band to keep a state in it wherever the corridor
//! runs — the thesis' coarse lattice lost them. Here every square the band crosses keeps one,
//! whatever the spacing.
//!
//! **Rewards.** `R(s) = p_d · b(V(s))`, the belief within the detector's view from `s`, with the
//! belief summed over squares of `search.reward_cell_m` and the view cast as a fan of rays over
//! the map (occlusion by occupied cells, [`super::detector`]).
//!
//! **Values.** `V(s) = R(s) + max over moves s → s' of γ^{c(s,s')} V(s')`, moves to the eight
//! neighbouring positions (any heading, cost the straight distance, where the straight line
//! stays passable) and to the neighbouring headings (cost `search.turn_cost_m_per_rad` per
//! radian), `γ = search.discount_per_m`; value iteration until the largest change is below
//! 1e-3 of the largest value (at most 300 sweeps: the policy needs the order of values, not their digits). The belief is held fixed over the horizon
//! (the thesis' simplification; the chair replans when it arrives, after the belief has
//! taken the observations made on the way).
//!
//! **Choice.** The policy of these values is followed from the chair's own state (each step to
//! the successor of greatest `γ^{c} V`) until it comes back to a state it passed; of the states
//! on that way, the one of greatest reward is the next pose — where the policy collects most,
//! not merely its first step, so the chair drives there whole and sweeps the way (the thesis
//! too sent a new pose only once the last was reached, to keep the chair from oscillating).
//! The other states follow in the ranking, those on the way by reward, then the rest of the
//! lattice by `γ^{d} R` with `d` the planner's travel cost from the chair; only states within
//! `search.horizon_m` are valued. Where the thesis gave an unreachable pose the minimum value
//! and chose again, here a pose given up (the caller's list) and the states within a spacing
//! of it get no reward before value iteration, and [`choose`] passes over a state whose field
//! does not reach the chair.

use std::f64::consts::TAU;
use std::sync::Arc;

use nalgebra::Point2;

use super::belief::ObjectBelief;
use super::config::SearchConfig;
use super::detector::{cast_ray, ray_step_rad};
use crate::costmap::raytrace::traverse_segment;
use crate::costmap::{Costmap, FREE, LETHAL, footprint_cost};
use crate::footprint::Footprint;
use crate::geometry::{Pose, angle_diff};
use crate::map::OccupancyGrid;
use crate::planner::search::{SearchGrid, cost_to_go};
use crate::planner::{CostField, CostWeights, PlannerConfig};

/// Value iteration stops when no value changed by more than this fraction of the largest …
const TOLERANCE: f64 = 1e-3;
/// … or after this many sweeps.
pub const MAX_SWEEPS: usize = 300;

/// What the POMDP is solved over.
#[derive(Debug, Clone, Copy)]
pub struct Problem<'a> {
    /// the map the detector's view is cast over (occlusion)
    pub map: &'a OccupancyGrid,
    /// the costmap the chair plans on (passability, travel costs); same lattice as `map`
    pub costmap: &'a Costmap,
    pub belief: &'a ObjectBelief,
    /// the chair's pose
    pub from: Pose,
    /// poses given up as unreachable
    pub given_up: &'a [Point2<f64>],
    pub config: &'a SearchConfig,
    pub planner: &'a PlannerConfig,
    /// the padded footprint: a state whose footprint would touch an obstacle is no state, and
    /// one whose footprint lies in the inflation (autonomous driving would dock there, slowly)
    /// is chosen only when no clear one is left
    pub footprint: &'a Footprint,
}

/// One state of the lattice with its reward and value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    pub pose: Pose,
    /// expected detection from it, `p_d · b(view)`
    pub reward: f64,
    /// its value after value iteration
    pub value: f64,
    /// the planner's travel cost from the chair, m
    pub travel_m: f64,
}

/// The solved lattice.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// every state, position-major (`orientations` per position)
    pub states: Vec<State>,
    pub orientations: usize,
    /// value-iteration sweeps until convergence
    pub sweeps: usize,
    /// indices into `states`, best first by `γ^{d} V`, the left-out states omitted
    pub ranking: Vec<usize>,
}

impl Solution {
    /// The best state, if any has value.
    pub fn best(&self) -> Option<&State> {
        self.ranking.first().map(|&i| &self.states[i])
    }
}

/// A position of the lattice: its cell and where it is.
#[derive(Debug, Clone, Copy)]
struct Position {
    point: Point2<f64>,
    travel_m: f64,
    block: (usize, usize),
}

/// Solves the POMDP of `problem` (see the module docs).
pub fn solve(problem: &Problem<'_>) -> Solution {
    let c = problem.config;
    let costmap = problem.costmap;
    let g = &costmap.geometry;
    let weights = CostWeights::new(problem.planner, g.resolution_m);
    let weight = |i: usize| costmap.cells.get(i).and_then(|&cost| weights.of_cost(cost));
    let grid = SearchGrid {
        width: g.width,
        height: g.height,
        cell_size_m: g.resolution_m,
    };
    let empty = Solution {
        states: Vec::new(),
        orientations: c.orientations,
        sweeps: 0,
        ranking: Vec::new(),
    };
    let Some(start) = start_cell(costmap, &problem.from, &weight) else {
        return empty;
    };
    // cost of the way from each cell to the chair (entering-cell weights: the way back differs
    // only by the two end cells' weights)
    let travel = cost_to_go(grid, start, weight);

    let positions = positions(problem, &travel, &weight);
    if positions.is_empty() {
        return empty;
    }
    let n = c.orientations;
    let mut rewards = rewards(problem, &positions);
    // the footprint at each state: touching an obstacle, no state; in the inflation, not a
    // first choice
    let mut clear = vec![true; rewards.len()];
    for (p, pos) in positions.iter().enumerate() {
        for j in 0..n {
            let s = p * n + j;
            if rewards[s] <= 1e-12 {
                continue;
            }
            let pose = Pose::new(pos.point.x, pos.point.y, heading(j, n));
            let cost = footprint_cost(costmap, problem.footprint, &pose);
            if cost == LETHAL {
                rewards[s] = 0.0;
            }
            clear[s] = cost == FREE;
        }
    }
    // a pose given up as unreachable loses its value, and so do the states beside it
    for (p, pos) in positions.iter().enumerate() {
        if problem
            .given_up
            .iter()
            .any(|q| (q - pos.point).norm() < c.spacing_m)
        {
            rewards[p * n..(p + 1) * n].fill(0.0);
        }
    }
    let neighbours = neighbours(costmap, &positions, &weight, c.discount_per_m);

    // value iteration (Gauss–Seidel)
    let gamma = c.discount_per_m;
    let turn = TAU / n as f64;
    let turn_factor = gamma.powf((c.turn_cost_m_per_rad * turn).max(1e-3));
    let mut value = rewards.clone();
    let mut best_of = vec![0.0f64; positions.len()];
    for (p, b) in best_of.iter_mut().enumerate() {
        *b = value[p * n..(p + 1) * n].iter().fold(0.0, |a, &v| a.max(v));
    }
    let mut sweeps = 0;
    while sweeps < MAX_SWEEPS {
        sweeps += 1;
        let mut change = 0.0f64;
        let mut largest = 0.0f64;
        for p in 0..positions.len() {
            let moves = neighbours[p]
                .iter()
                .map(|&(q, factor)| factor * best_of[q])
                .fold(0.0, f64::max);
            for j in 0..n {
                let s = p * n + j;
                let turns = if n > 1 {
                    let left = value[p * n + (j + 1) % n];
                    let right = value[p * n + (j + n - 1) % n];
                    turn_factor * left.max(right)
                } else {
                    0.0
                };
                let v = rewards[s] + moves.max(turns);
                change = change.max((v - value[s]).abs());
                largest = largest.max(v);
                value[s] = v;
            }
            best_of[p] = value[p * n..(p + 1) * n].iter().fold(0.0, |a, &v| a.max(v));
        }
        if change <= TOLERANCE * largest {
            break;
        }
    }

    // the chair's own state is where it already is
    let chair_block = block_of(g, problem.from.position(), c.spacing_m);
    let own_position = positions.iter().position(|p| Some(p.block) == chair_block);
    let own = own_position.map(|p| p * n + nearest_heading(problem.from.theta, n));

    // the policy from the chair's state, followed until it comes back to a state it passed
    let successor = |s: usize| -> Option<usize> {
        let (p, j) = (s / n, s % n);
        let mut best: Option<(f64, usize)> = None;
        let mut consider = |t: usize, factor: f64| {
            let v = factor * value[t];
            if best.is_none_or(|(bv, _)| v > bv) {
                best = Some((v, t));
            }
        };
        for &(q, factor) in &neighbours[p] {
            for jj in 0..n {
                consider(q * n + jj, factor);
            }
        }
        if n > 1 {
            consider(p * n + (j + 1) % n, turn_factor);
            consider(p * n + (j + n - 1) % n, turn_factor);
        }
        best.filter(|(v, _)| *v > 0.0).map(|(_, t)| t)
    };
    let mut rollout = Vec::new();
    if let Some(mut s) = own {
        let mut passed = vec![false; value.len()];
        passed[s] = true;
        while let Some(t) = successor(s) {
            if passed[t] {
                break;
            }
            passed[t] = true;
            rollout.push(t);
            s = t;
        }
    }
    // on the way: best reward first; the rest of the lattice after, by discounted reward
    let mut on_way: Vec<usize> = rollout
        .iter()
        .copied()
        .filter(|&s| rewards[s] > 1e-12)
        .collect();
    on_way.sort_by(|&a, &b| {
        clear[b]
            .cmp(&clear[a])
            .then(rewards[b].total_cmp(&rewards[a]))
            .then(a.cmp(&b))
    });
    let mut ranked = vec![false; value.len()];
    for &s in &on_way {
        ranked[s] = true;
    }
    let mut rest: Vec<(usize, f64)> = (0..value.len())
        .filter(|&s| Some(s) != own && rewards[s] > 1e-12 && !ranked[s])
        .map(|s| (s, gamma.powf(positions[s / n].travel_m) * rewards[s]))
        .collect();
    rest.sort_by(|a, b| {
        clear[b.0]
            .cmp(&clear[a.0])
            .then(b.1.total_cmp(&a.1))
            .then(a.0.cmp(&b.0))
    });
    let ranking: Vec<usize> = on_way
        .into_iter()
        .chain(rest.into_iter().map(|(s, _)| s))
        .collect();

    let states: Vec<State> = positions
        .iter()
        .enumerate()
        .flat_map(|(p, pos)| {
            let (rewards, value) = (&rewards, &value);
            (0..n).map(move |j| State {
                pose: Pose::new(pos.point.x, pos.point.y, heading(j, n)),
                reward: rewards[p * n + j],
                value: value[p * n + j],
                travel_m: pos.travel_m,
            })
        })
        .collect();
    Solution {
        states,
        orientations: n,
        sweeps,
        ranking,
    }
}

/// The next pose and the field that leads there: the best state of `solution` whose field
/// reaches the chair; states that turn out unreachable lose their place and the next is taken
/// (at most `tries` fields are computed). Also returns the poses found unreachable.
pub fn choose(
    solution: &Solution,
    costmap: &Arc<Costmap>,
    from: &Pose,
    planner: &PlannerConfig,
    tries: usize,
) -> (Option<(State, CostField)>, Vec<Point2<f64>>) {
    let mut unreachable = Vec::new();
    for &i in solution.ranking.iter().take(tries) {
        let state = solution.states[i];
        let field = CostField::compute(Arc::clone(costmap), state.pose, planner);
        if field.is_reachable_from(from) {
            return (Some((state, field)), unreachable);
        }
        unreachable.push(state.pose.position());
    }
    (None, unreachable)
}

fn heading(j: usize, n: usize) -> f64 {
    crate::geometry::normalize_angle(TAU * j as f64 / n as f64)
}

fn nearest_heading(theta: f64, n: usize) -> usize {
    let step = TAU / n as f64;
    ((theta.rem_euclid(TAU) / step).round() as usize) % n
}

fn block_of(
    g: &crate::map::GridGeometry,
    point: Point2<f64>,
    spacing_m: f64,
) -> Option<(usize, usize)> {
    let k = cells_per(spacing_m, g.resolution_m);
    g.cell_of(point).map(|(ix, iy)| (ix / k, iy / k))
}

fn cells_per(side_m: f64, resolution_m: f64) -> usize {
    ((side_m / resolution_m).round() as usize).max(1)
}

/// The chair's cell, or the nearest passable one within two cells (a chair whose centre sits
/// on an inflated cell at the edge of the inscribed radius).
fn start_cell(
    costmap: &Costmap,
    from: &Pose,
    weight: &impl Fn(usize) -> Option<f64>,
) -> Option<usize> {
    let g = &costmap.geometry;
    let (ix, iy) = g.cell_of(from.position())?;
    let mut best: Option<(i64, usize)> = None;
    for dy in -2i64..=2 {
        for dx in -2i64..=2 {
            let (x, y) = (ix as i64 + dx, iy as i64 + dy);
            if x < 0 || y < 0 || x as usize >= g.width || y as usize >= g.height {
                continue;
            }
            let i = g.index(x as usize, y as usize);
            let d = dx * dx + dy * dy;
            if weight(i).is_some() && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, i));
            }
        }
    }
    best.map(|(_, i)| i)
}

/// One position per square of the lattice that holds a reachable passable cell within the
/// horizon: its cheapest cell, ties to the square's centre.
fn positions(
    problem: &Problem<'_>,
    travel: &[f64],
    weight: &impl Fn(usize) -> Option<f64>,
) -> Vec<Position> {
    let g = &problem.costmap.geometry;
    let c = problem.config;
    let k = cells_per(c.spacing_m, g.resolution_m);
    let (bw, bh) = (g.width.div_ceil(k), g.height.div_ceil(k));
    let mut out = Vec::new();
    for by in 0..bh {
        for bx in 0..bw {
            let centre = (
                (bx * k) as f64 + k as f64 / 2.0,
                (by * k) as f64 + k as f64 / 2.0,
            );
            let mut best: Option<(f64, f64, usize)> = None;
            for iy in by * k..((by + 1) * k).min(g.height) {
                for ix in bx * k..((bx + 1) * k).min(g.width) {
                    let i = g.index(ix, iy);
                    let Some(w) = weight(i) else { continue };
                    if travel[i].is_nan() || travel[i] > c.horizon_m {
                        continue;
                    }
                    let d = (ix as f64 + 0.5 - centre.0).hypot(iy as f64 + 0.5 - centre.1);
                    let better = best.is_none_or(|(bw_, bd, _)| w < bw_ || (w == bw_ && d < bd));
                    if better {
                        best = Some((w, d, i));
                    }
                }
            }
            if let Some((_, _, i)) = best {
                let (ix, iy) = g.cell(i);
                out.push(Position {
                    point: g.cell_center(ix, iy),
                    travel_m: travel[i],
                    block: (bx, by),
                });
            }
        }
    }
    out
}

/// `R(s)` for every state: the belief summed over reward squares, the view from each position
/// cast once as a full fan of rays, each ray's squares counted once per heading whose sector
/// holds the ray.
fn rewards(problem: &Problem<'_>, positions: &[Position]) -> Vec<f64> {
    let c = problem.config;
    let d = &c.detector;
    let map = problem.map;
    let g = &map.geometry;
    let k = cells_per(c.reward_cell_m, g.resolution_m);
    let bw = g.width.div_ceil(k);
    let bh = g.height.div_ceil(k);
    let mut coarse = vec![0.0f64; bw * bh];
    for (i, p) in problem.belief.probabilities().into_iter().enumerate() {
        if p > 0.0 && i < g.cell_count() {
            let (ix, iy) = g.cell(i);
            coarse[(iy / k) * bw + ix / k] += p;
        }
    }
    let n = c.orientations;
    let step = ray_step_rad(k as f64 * g.resolution_m, d.range_m);
    let rays = (TAU / step).ceil() as usize;
    let half_fov = d.fov_rad / 2.0;
    let mut stamp = vec![u32::MAX; coarse.len()];
    let mut stamp_id = 0u32;
    let mut blocks: Vec<u32> = Vec::new();
    let mut ray_ranges: Vec<(f64, usize, usize)> = Vec::with_capacity(rays);
    let mut out = vec![0.0; positions.len() * n];
    for (p, pos) in positions.iter().enumerate() {
        blocks.clear();
        ray_ranges.clear();
        let from = pos.point;
        for r in 0..rays {
            let angle = TAU * r as f64 / rays as f64;
            let start = blocks.len();
            let mut last = u32::MAX;
            cast_ray(map, from, angle, d.range_m, |ix, iy, _| {
                let b = ((iy / k) * bw + ix / k) as u32;
                if b != last {
                    blocks.push(b);
                    last = b;
                }
            });
            ray_ranges.push((angle, start, blocks.len()));
        }
        for j in 0..n {
            let theta = heading(j, n);
            stamp_id = stamp_id.wrapping_add(1);
            if stamp_id == u32::MAX {
                stamp.fill(u32::MAX - 1);
                stamp_id = 0;
            }
            let mut sum = 0.0;
            for &(angle, s, e) in &ray_ranges {
                if angle_diff(angle, theta).abs() > half_fov + 1e-9 {
                    continue;
                }
                for &b in &blocks[s..e] {
                    let b = b as usize;
                    if stamp[b] != stamp_id {
                        stamp[b] = stamp_id;
                        sum += coarse[b];
                    }
                }
            }
            out[p * n + j] = d.p_detect * sum;
        }
    }
    out
}

/// The moves between positions: to each of the eight neighbouring squares' positions whose
/// straight line from this one crosses only passable cells, with the discount `γ^length`.
fn neighbours(
    costmap: &Costmap,
    positions: &[Position],
    weight: &impl Fn(usize) -> Option<f64>,
    gamma: f64,
) -> Vec<Vec<(usize, f64)>> {
    let g = &costmap.geometry;
    let by_block: std::collections::HashMap<(usize, usize), usize> = positions
        .iter()
        .enumerate()
        .map(|(i, p)| (p.block, i))
        .collect();
    positions
        .iter()
        .map(|p| {
            let mut out = Vec::new();
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    if dx == 0 && dy == 0 {
                        continue;
                    }
                    let (bx, by) = (p.block.0 as i64 + dx, p.block.1 as i64 + dy);
                    if bx < 0 || by < 0 {
                        continue;
                    }
                    let Some(&q) = by_block.get(&(bx as usize, by as usize)) else {
                        continue;
                    };
                    let to = positions[q].point;
                    let (x0, y0) = g.grid_coords(p.point);
                    let (x1, y1) = g.grid_coords(to);
                    let clear = traverse_segment(x0, y0, x1, y1, |cx, cy| {
                        cx >= 0
                            && cy >= 0
                            && (cx as usize) < g.width
                            && (cy as usize) < g.height
                            && weight(g.index(cx as usize, cy as usize)).is_some()
                    });
                    if clear {
                        out.push((q, gamma.powf((to - p.point).norm())));
                    }
                }
            }
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::costmap::LayeredCostmap;
    use crate::map::{GridGeometry, OCCUPANCY_OCCUPIED};
    use crate::search::detector::visible_cells;

    /// A grid of `w × h` cells of 0.05 m, walls on the border and wherever `wall(ix, iy)`.
    fn map(w: usize, h: usize, wall: impl Fn(usize, usize) -> bool) -> OccupancyGrid {
        let mut m = OccupancyGrid::filled(
            GridGeometry {
                width: w,
                height: h,
                resolution_m: 0.05,
                origin: Pose::new(0.0, 0.0, 0.0),
            },
            0,
        );
        for iy in 0..h {
            for ix in 0..w {
                if ix == 0 || iy == 0 || ix == w - 1 || iy == h - 1 || wall(ix, iy) {
                    let i = m.geometry.index(ix, iy);
                    m.data[i] = OCCUPANCY_OCCUPIED;
                }
            }
        }
        m
    }

    fn costmap(map: &OccupancyGrid, config: &Config) -> Costmap {
        LayeredCostmap::new(map, &config.costmap, &config.robot.footprint)
            .master()
            .clone()
    }

    fn solve_on(
        map: &OccupancyGrid,
        belief: &ObjectBelief,
        from: Pose,
        given_up: &[Point2<f64>],
    ) -> (Solution, Costmap, Config) {
        let config = Config::default();
        let costmap = costmap(map, &config);
        let search = SearchConfig::default();
        let problem = Problem {
            map,
            costmap: &costmap,
            belief,
            from,
            given_up,
            config: &search,
            planner: &config.planner,
            footprint: &config.padded_footprint(),
        };
        (solve(&problem), costmap, config)
    }

    #[test]
    fn picks_the_state_that_sees_the_most_mass_nearby() {
        // an 8 m × 6 m room; a detection from the top-right corner looking into it makes the
        // mass there heavy
        let m = map(160, 120, |_, _| false);
        let search = SearchConfig::default();
        let mut belief = ObjectBelief::uniform(&m);
        let hot = visible_cells(&search.detector, &m, &Pose::new(7.0, 5.0, -2.4));
        belief.observe(&search.detector, &hot, true);
        let hot_mass = belief.mass(&hot);
        let from = Pose::new(1.0, 1.0, 0.0);
        let (solution, _, _) = solve_on(&m, &belief, from, &[]);
        let best = *solution.best().expect("a next pose");
        let sees = visible_cells(&search.detector, &m, &best.pose);
        let seen_hot: f64 = belief.mass(
            &sees
                .iter()
                .copied()
                .filter(|i| hot.binary_search(i).is_ok())
                .collect::<Vec<_>>(),
        );
        assert!(
            seen_hot > 0.5 * hot_mass,
            "best {:?} sees {seen_hot} of the hot {hot_mass}",
            best.pose
        );
        // and it is the best reward within 2 m of itself, give or take the value of what is
        // beyond
        assert!(best.reward > 0.0 && best.value >= best.reward);
        assert!(solution.sweeps > 1 && solution.sweeps < MAX_SWEEPS);
    }

    #[test]
    fn a_one_metre_corridor_keeps_its_states() {
        // two 4 m rooms joined by a 1 m wide, 4 m long corridor (x from 4 to 8 m, y 2.5–3.5 m)
        let m = map(240, 120, |ix, iy| {
            let x = ix as f64 * 0.05;
            let y = iy as f64 * 0.05;
            (4.0..8.0).contains(&x) && !(2.5..3.5).contains(&y)
        });
        let belief = ObjectBelief::uniform(&m);
        let (solution, _, config) = solve_on(&m, &belief, Pose::new(2.0, 3.0, 0.0), &[]);
        let n = solution.orientations;
        let in_corridor: Vec<&State> = solution
            .states
            .iter()
            .step_by(n)
            .filter(|s| (4.0..8.0).contains(&s.pose.x))
            .collect();
        // one position per 0.5 m square the band crosses: all 8 along the corridor
        assert!(
            in_corridor.len() >= 8,
            "{} positions in the corridor",
            in_corridor.len()
        );
        assert!(in_corridor.iter().all(|s| s.travel_m.is_finite()));
        // the far room is reached through it
        assert!(solution.states.iter().any(|s| s.pose.x > 9.0));
        // the band the chair's centre may use is narrower than the lattice spacing
        let r = config.padded_footprint().inscribed_radius_m();
        assert!(1.0 - 2.0 * r < SearchConfig::default().spacing_m, "r = {r}");
    }

    #[test]
    fn a_slanted_corridor_keeps_a_state_in_every_square_it_crosses() {
        // two rooms joined by a 1 m wide corridor slanting at about 27° (x from 3 to 9 m): the
        // band the chair's centre may use crosses squares whose centres lie outside it, which a
        // lattice of square centres loses and this one keeps
        let (x0, y0, slope) = (3.0, 1.5, 0.5f64);
        let m = map(240, 140, |ix, iy| {
            let (x, y) = (ix as f64 * 0.05 + 0.025, iy as f64 * 0.05 + 0.025);
            let off_line = (y - y0 - slope * (x - x0)).abs() / slope.hypot(1.0);
            (3.0..9.0).contains(&x) && off_line > 0.5
        });
        let belief = ObjectBelief::uniform(&m);
        let (solution, costmap, _) = solve_on(&m, &belief, Pose::new(1.5, 1.5, 0.0), &[]);
        let square = |x: f64, y: f64| ((x / 0.5).floor() as i64, (y / 0.5).floor() as i64);
        let inside = |(bx, _): (i64, i64)| (7..17).contains(&bx); // x in [3.5, 8.5)
        // the squares of the corridor holding a cell the chair's centre may occupy: one the
        // planner passes, clear of the padded footprint's band
        let g = costmap.geometry;
        let weights = CostWeights::new(&Config::default().planner, g.resolution_m);
        let mut expected: Vec<(i64, i64)> = (0..g.cell_count())
            .filter(|&i| weights.of_cost(costmap.cells[i]).is_some())
            .map(|i| {
                let (ix, iy) = g.cell(i);
                let c = g.cell_center(ix, iy);
                square(c.x, c.y)
            })
            .filter(|&b| inside(b))
            .collect();
        expected.sort_unstable();
        expected.dedup();
        let mut kept: Vec<(i64, i64)> = solution
            .states
            .iter()
            .step_by(solution.orientations)
            .map(|s| square(s.pose.x, s.pose.y))
            .filter(|&b| inside(b))
            .collect();
        kept.sort_unstable();
        assert!(expected.len() >= 20, "{} squares", expected.len());
        assert_eq!(kept, expected, "the corridor's squares with a state");
        // and the far room is reached through it
        assert!(solution.states.iter().any(|s| s.pose.x > 9.5));
    }

    #[test]
    fn unreachable_poses_are_dropped() {
        // a closed 2 m room on the right: free, in the belief, never a state
        let m = map(200, 100, |ix, iy| {
            let x = ix as f64 * 0.05;
            let y = iy as f64 * 0.05;
            (x - 7.0).abs() < 0.05 && y < 5.0 || (y - 2.0).abs() < 0.05 && x > 7.0
        });
        let belief = ObjectBelief::uniform(&m);
        let i = m.geometry.index(170, 20);
        assert!(
            belief.probability(i) > 0.0,
            "the closed room is in the belief"
        );
        let from = Pose::new(1.0, 1.0, 0.0);
        let (solution, costmap, config) = solve_on(&m, &belief, from, &[]);
        assert!(!solution.states.is_empty());
        assert!(
            solution
                .states
                .iter()
                .all(|s| !(s.pose.x > 7.0 && s.pose.y < 2.0)),
            "no state in the closed room"
        );
        // a pose given up loses its value: the next best is chosen
        let best = solution.best().unwrap().pose;
        let (again, _, _) = solve_on(&m, &belief, from, &[best.position()]);
        let next = again.best().unwrap().pose;
        assert!(
            (next.position() - best.position()).norm() >= 0.5,
            "{best:?} {next:?}"
        );
        // and `choose` passes over a state whose field does not reach the chair
        let arc = Arc::new(costmap);
        let mut ranked = solution.clone();
        let mut closed = solution.states[ranked.ranking[0]];
        closed.pose = Pose::new(8.5, 1.0, 0.0);
        ranked.states.push(closed);
        ranked.ranking.insert(0, ranked.states.len() - 1);
        let (chosen, unreachable) = choose(&ranked, &arc, &from, &config.planner, 3);
        assert_eq!(unreachable, vec![Point2::new(8.5, 1.0)]);
        assert_eq!(chosen.unwrap().0.pose, best);
    }
}
