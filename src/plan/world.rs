//! The world the route must stay clear in: the field boundary as a wall and
//! every blocking obstacle grown by the safety margin.
//!
//! # Growing
//! An obstacle blocks when its height is not at least 1 m below the spray
//! altitude (`height > altitude - 1`); lower ones are overflown. A blocking
//! obstacle is replaced by a polygon that CONTAINS its Minkowski sum with a
//! disc of radius `safety_margin`: the disc is approximated by a regular
//! 32-gon whose edges are tangent to it (vertices at `r / cos(π/32)`), so
//! every point within the margin of the obstacle is inside the grown ring.
//! Convex polygons and circles: convex hull of the vertices plus the 32-gon.
//! Non-convex polygons: union (geo `BooleanOps`) of the polygon and one
//! capsule per edge; holes of the union are filled (an enclosed courtyard
//! cannot be reached anyway). Overlapping grown obstacles are kept apart:
//! every check tests each of them, so a point or segment in their union is
//! blocked.
//!
//! # Exactness and tolerance
//! Checks are exact on the grown rings, with a 1 µm tolerance: a segment
//! that touches a grown corner or runs along a grown edge is clear, one that
//! dips into the interior is not.
//!
//! # Clearance of the flown path
//! A multicopter rounds each pass-through waypoint within its waypoint
//! radius `r`: its path stays inside the triangle (`p_in`, corner, `p_out`)
//! where `p_in`/`p_out` lie `min(r, half the segment)` before/after the
//! corner. [`World::flown_path_clear`] checks the polyline, every chord
//! `p_in -> p_out`, and that no obstacle or field vertex lies inside any such
//! triangle; together these prove the whole triangle (and so the flown path)
//! is clear. The leg planners (see `legs.rs`) place detour corners on the
//! grown obstacles offset outward by a small extra amount, push a corner
//! that fails this check outward, and plan again with a larger extra amount
//! if that is not enough.

use crate::plan::error::PlanError;
use crate::plan::geom::{self, pt, Bbox, Pt, CIRCLE_SEGMENTS, TOUCH_TOL};
use crate::plan::types::GrownObstacle;
use crate::scenario::model::{Obstacle, Problem, Shape};

/// Extra radius added to the disc before a boolean union, to cover the
/// union's snapping of coordinates to its integer grid.
const UNION_PAD: f64 = 1e-5;

/// Field wall plus grown blocking obstacles. Built once per problem.
#[derive(Clone, Debug)]
pub struct World {
    field: Vec<Pt>,
    field_box: Bbox,
    field_convex: bool,
    /// Field edges with their lengths.
    field_edges: Vec<(Pt, Pt, f64)>,
    /// The field's edges bucketed for the point and segment tests.
    field_grid: geom::EdgeGrid,
    grown: Vec<GrownObstacle>,
    boxes: Vec<Bbox>,
    overflown: Vec<String>,
    margin: f64,
    waypoint_radius: f64,
}

impl World {
    /// Grows every obstacle whose height is not at least 1 m below
    /// `vehicle.altitude` (`height > altitude - 1.0` blocks; lower ones are
    /// overflown) by `planner.safety_margin`.
    ///
    /// Errors: home or a spray point inside a grown obstacle ->
    /// [`PlanError::InsideObstacle`] (item = spray point id or "home").
    pub fn new(problem: &Problem) -> Result<World, PlanError> {
        let world = World::build(
            &problem.field,
            &problem.obstacles,
            problem.vehicle.altitude,
            problem.planner.safety_margin,
            problem.vehicle.waypoint_radius,
        );
        world.check_point("home", problem.home)?;
        for sp in &problem.spray_points {
            world.check_point(&sp.id, sp.at)?;
        }
        Ok(world)
    }

    /// Builds the world without checking any point.
    pub fn build(
        field: &[Pt],
        obstacles: &[Obstacle],
        altitude: f64,
        margin: f64,
        waypoint_radius: f64,
    ) -> World {
        let margin = if margin.is_finite() {
            margin.max(0.0)
        } else {
            0.0
        };
        let field = geom::ccw(geom::dedup_ring(field));
        let mut grown = Vec::new();
        let mut overflown = Vec::new();
        for ob in obstacles {
            // NaN heights block (never overfly what we cannot judge).
            let low = ob.height <= altitude - 1.0;
            if low {
                overflown.push(ob.id.clone());
                continue;
            }
            grown.extend(grow(ob, margin));
        }
        let boxes = grown
            .iter()
            .map(|g| Bbox::of(&g.ring).expand(TOUCH_TOL))
            .collect();
        World {
            field_edges: geom::edges(&field)
                .map(|(a, b)| (a, b, geom::dist(a, b)))
                .collect(),
            field_box: Bbox::of(&field),
            field_convex: geom::is_convex(&field),
            field_grid: geom::EdgeGrid::new(&field, TOUCH_TOL),
            field,
            grown,
            boxes,
            overflown,
            margin,
            waypoint_radius: if waypoint_radius.is_finite() {
                waypoint_radius.max(0.0)
            } else {
                0.0
            },
        }
    }

    /// Error if `p` is inside a grown obstacle (naming both) .
    pub fn check_point(&self, item: &str, p: Pt) -> Result<(), PlanError> {
        if let Some(g) = self.blocking_at(p) {
            return Err(PlanError::InsideObstacle {
                item: item.to_string(),
                obstacle: g.id.clone(),
                margin: self.margin,
            });
        }
        Ok(())
    }

    /// The first grown obstacle whose interior contains `p`.
    pub fn blocking_at(&self, p: Pt) -> Option<&GrownObstacle> {
        self.grown
            .iter()
            .zip(&self.boxes)
            .find(|(g, bx)| {
                !geom::is_finite(p)
                    || (bx.contains(p) && geom::inside_deeper(p, &g.ring, TOUCH_TOL))
            })
            .map(|(g, _)| g)
    }

    /// Blocking obstacles grown by the margin (for exports: fence, SVG).
    pub fn grown(&self) -> &[GrownObstacle] {
        &self.grown
    }

    /// Ids of obstacles low enough to overfly.
    pub fn overflown(&self) -> &[String] {
        &self.overflown
    }

    /// The field boundary, counter-clockwise.
    pub fn field(&self) -> &[Pt] {
        &self.field
    }

    pub fn field_bbox(&self) -> Bbox {
        self.field_box
    }

    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// The vehicle's waypoint radius this world was built with (metres).
    pub fn waypoint_radius(&self) -> f64 {
        self.waypoint_radius
    }

    /// Inside the field (boundary counts) and not inside any grown obstacle's interior.
    pub fn point_free(&self, p: Pt) -> bool {
        geom::is_finite(p)
            && self.field_box.expand(TOUCH_TOL).contains(p)
            && !self.field_grid.outside_beyond(p, TOUCH_TOL)
            && self.blocking_at(p).is_none()
    }

    /// Distance from `p` to the nearest grown-obstacle boundary or field
    /// wall, capped at `cap` (cheap when everything is farther than `cap`).
    pub fn clearance(&self, p: Pt, cap: f64) -> f64 {
        let mut best = cap;
        for (g, bx) in self.grown.iter().zip(&self.boxes) {
            if bx.dist(p) < best {
                best = best.min(geom::dist_to_ring(p, &g.ring));
            }
        }
        for &(a, b, _) in &self.field_edges {
            if Bbox::of(&[a, b]).dist(p) < best {
                best = best.min(geom::dist_point_segment(p, a, b));
            }
        }
        best
    }

    /// Exact: the segment stays in the field and never enters a grown
    /// obstacle's interior (touching allowed within 1 µm).
    pub fn segment_clear(&self, a: Pt, b: Pt) -> bool {
        if !geom::is_finite(a) || !geom::is_finite(b) {
            return false;
        }
        if self.field_convex {
            if !self.inside_convex_field(a) || !self.inside_convex_field(b) {
                return false;
            }
        } else if self.field_grid.segment_leaves(a, b, TOUCH_TOL) {
            return false;
        }
        self.obstacles_clear(a, b)
    }

    /// Inside the (convex) field or within the tolerance of it: on the
    /// inner side of every edge's line.
    fn inside_convex_field(&self, p: Pt) -> bool {
        self.field_edges
            .iter()
            .all(|&(a, b, len)| geom::orient(a, b, p) >= -TOUCH_TOL * len)
    }

    /// The segment enters no grown obstacle (the field is not checked).
    pub fn obstacles_clear(&self, a: Pt, b: Pt) -> bool {
        self.grown.iter().zip(&self.boxes).all(|(g, bx)| {
            !bx.meets_segment(a, b) || !geom::segment_enters_ring(a, b, &g.ring, TOUCH_TOL)
        })
    }

    /// Every segment of the polyline is clear (a single point: that it is free).
    pub fn path_clear(&self, path: &[Pt]) -> bool {
        match path {
            [] => false,
            [p] => self.point_free(*p),
            _ => path.windows(2).all(|w| self.segment_clear(w[0], w[1])),
        }
    }

    /// Clearance of the path a multicopter really flies: each interior
    /// (pass-through) vertex is rounded within `radius`, staying inside the
    /// triangle (`p_in`, corner, `p_out`), `p_in`/`p_out` at
    /// `min(radius, half the segment)` from the corner. True if the polyline
    /// is clear, every chord `p_in -> p_out` is clear and no obstacle or field
    /// vertex lies inside a rounding triangle.
    pub fn flown_path_clear(&self, path: &[Pt], radius: f64) -> bool {
        if !self.path_clear(path) {
            return false;
        }
        let radius = if radius.is_finite() {
            radius.max(0.0)
        } else {
            0.0
        };
        if radius <= 0.0 {
            return true;
        }
        path.windows(3)
            .all(|w| self.corner_clear(w[0], w[1], w[2], radius))
    }

    /// The rounding triangle of corner `c` (between `a` and `b`) is clear
    /// (its sides are not checked).
    pub(crate) fn corner_clear(&self, a: Pt, c: Pt, b: Pt, radius: f64) -> bool {
        let la = geom::dist(a, c);
        let lb = geom::dist(b, c);
        if la <= 0.0 || lb <= 0.0 {
            return true;
        }
        let p_in = geom::lerp(c, a, radius.min(la / 2.0) / la);
        let p_out = geom::lerp(c, b, radius.min(lb / 2.0) / lb);
        if geom::orient(p_in, c, p_out).abs() <= 1e-12 {
            return true;
        }
        if !self.segment_clear(p_in, p_out) {
            return false;
        }
        let tri = Bbox::of(&[p_in, c, p_out]);
        let inside = |v: &Pt| {
            tri.contains(*v) && geom::point_strictly_in_triangle(*v, p_in, c, p_out, TOUCH_TOL)
        };
        if self.field.iter().any(inside) {
            return false;
        }
        !self.grown.iter().zip(&self.boxes).any(|(g, bx)| {
            let overlaps = bx.min.x <= tri.max.x
                && bx.max.x >= tri.min.x
                && bx.min.y <= tri.max.y
                && bx.max.y >= tri.min.y;
            overlaps && g.ring.iter().any(inside)
        })
    }
}

/// The grown shapes of one obstacle (usually one ring).
fn grow(ob: &Obstacle, margin: f64) -> Vec<GrownObstacle> {
    match &ob.shape {
        Shape::Circle { center, radius } => {
            let r = radius.max(0.0) + margin;
            vec![GrownObstacle {
                id: ob.id.clone(),
                ring: geom::circumscribed_polygon(*center, r, CIRCLE_SEGMENTS),
                circle: Some((*center, r)),
                height: ob.height,
            }]
        }
        Shape::Polygon(ring) => grow_polygon(ring, margin)
            .into_iter()
            .map(|ring| GrownObstacle {
                id: ob.id.clone(),
                ring,
                circle: None,
                height: ob.height,
            })
            .collect(),
    }
}

/// Rings containing `ring ⊕ disc(margin)`.
pub(crate) fn grow_polygon(ring: &[Pt], margin: f64) -> Vec<Vec<Pt>> {
    let ring: Vec<Pt> = geom::dedup_ring(ring)
        .into_iter()
        .filter(|p| geom::is_finite(*p))
        .collect();
    let disc = geom::circumscribed_polygon(pt(0.0, 0.0), margin, CIRCLE_SEGMENTS);
    let sums = |pts: &[Pt], disc: &[Pt]| -> Vec<Pt> {
        pts.iter()
            .flat_map(|p| disc.iter().map(move |d| geom::add(*p, *d)))
            .collect()
    };
    let hull_of_all = || vec![geom::convex_hull(&sums(&ring, &disc))];
    if ring.len() < 3 || geom::is_convex(&ring) || margin <= 0.0 {
        if ring.len() >= 3 && margin <= 0.0 && !geom::is_convex(&ring) {
            return vec![geom::ccw(ring)];
        }
        return hull_of_all();
    }
    use geo::{unary_union, LineString, Polygon};
    let pad_disc = geom::circumscribed_polygon(pt(0.0, 0.0), margin + UNION_PAD, CIRCLE_SEGMENTS);
    let to_poly = |r: Vec<Pt>| Polygon::new(LineString::from(r), vec![]);
    let mut parts = vec![to_poly(ring.clone())];
    for (a, b) in geom::edges(&ring) {
        parts.push(to_poly(geom::convex_hull(&sums(&[a, b], &pad_disc))));
    }
    let union = unary_union(&parts);
    let rings: Vec<Vec<Pt>> = union
        .0
        .iter()
        .map(|p| geom::ccw(geom::dedup_ring(&p.exterior().0)))
        .filter(|r| r.len() >= 3 && geom::signed_area2(r).abs() > 1e-9)
        .collect();
    if rings.is_empty() {
        hull_of_all()
    } else {
        rings
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::testutil::{
        barn_problem, circle, poly, square, square_field_with, test_problem,
    };

    #[test]
    fn grown_ring_contains_every_point_within_the_margin() {
        let shapes = vec![
            vec![pt(0.0, 0.0), pt(10.0, 0.0), pt(10.0, 6.0), pt(0.0, 6.0)],
            // L shape (non-convex)
            vec![
                pt(0.0, 0.0),
                pt(10.0, 0.0),
                pt(10.0, 3.0),
                pt(3.0, 3.0),
                pt(3.0, 10.0),
                pt(0.0, 10.0),
            ],
            // thin sliver and a triangle
            vec![pt(0.0, 0.0), pt(20.0, 0.5), pt(0.0, 1.0)],
        ];
        let margin = 2.0;
        for shape in shapes {
            let rings = grow_polygon(&shape, margin);
            let inside_some = |p: Pt| rings.iter().any(|r| geom::ring_depth(p, r) >= -1e-9);
            // sample points at distance <= margin from the boundary and inside
            for (a, b) in geom::edges(&shape) {
                for i in 0..=20 {
                    let q = geom::lerp(a, b, i as f64 / 20.0);
                    for k in 0..64 {
                        let ang = k as f64 * std::f64::consts::PI / 32.0;
                        for d in [0.5, 1.0, 1.999, 2.0] {
                            let p = pt(q.x + d * ang.cos(), q.y + d * ang.sin());
                            assert!(
                                inside_some(p),
                                "{p:?} within margin of {shape:?} but outside grown"
                            );
                        }
                    }
                }
            }
            // and the grown ring is not absurdly large: 3 m away is outside
            assert!(!inside_some(pt(-3.0, -3.0)));
        }
    }

    #[test]
    fn grown_circle_contains_every_point_within_the_margin() {
        let p = square_field_with(vec![circle("pole", 50.0, 50.0, 1.5)]);
        let w = World::new(&p).unwrap();
        let g = &w.grown()[0];
        assert_eq!(g.circle, Some((pt(50.0, 50.0), 3.5)));
        for k in 0..360 {
            let a = (k as f64).to_radians();
            let p = pt(50.0 + 3.5 * a.cos(), 50.0 + 3.5 * a.sin());
            assert!(geom::ring_depth(p, &g.ring) >= -1e-9);
        }
    }

    #[test]
    fn point_inside_grown_obstacle_names_both_ids() {
        // P2 is 1 m from the barn wall: outside the barn, inside its 2 m margin
        let p = test_problem(
            square(0.0, 0.0, 100.0),
            pt(5.0, 5.0),
            &[(90.0, 90.0), (39.0, 50.0)],
            vec![poly(
                "barn",
                &[(40.0, 40.0), (60.0, 40.0), (60.0, 60.0), (40.0, 60.0)],
            )],
        );
        let err = World::new(&p).unwrap_err();
        assert_eq!(
            err,
            PlanError::InsideObstacle {
                item: "P2".into(),
                obstacle: "barn".into(),
                margin: 2.0
            }
        );
        assert!(err.to_string().contains("P2") && err.to_string().contains("barn"));

        let mut p2 = p.clone();
        p2.spray_points.truncate(1);
        p2.home = pt(50.0, 61.0);
        let err = World::new(&p2).unwrap_err();
        assert!(
            matches!(err, PlanError::InsideObstacle { ref item, ref obstacle, .. } if item == "home" && obstacle == "barn")
        );
    }

    #[test]
    fn low_obstacle_is_overflown_and_does_not_block() {
        let mut shed = poly(
            "shed",
            &[(40.0, 40.0), (60.0, 40.0), (60.0, 60.0), (40.0, 60.0)],
        );
        shed.height = 3.9; // altitude 5: 1.1 m below -> overflown
        let mut wall = poly(
            "wall",
            &[(40.0, 70.0), (60.0, 70.0), (60.0, 72.0), (40.0, 72.0)],
        );
        wall.height = 4.5; // only 0.5 m below: blocks
        let p = test_problem(
            square(0.0, 0.0, 100.0),
            pt(5.0, 5.0),
            &[(50.0, 50.0)],
            vec![shed, wall],
        );
        let w = World::new(&p).unwrap();
        assert_eq!(w.overflown(), ["shed".to_string()]);
        assert_eq!(w.grown().len(), 1);
        assert!(w.segment_clear(pt(0.0, 50.0), pt(100.0, 50.0)));
        assert!(!w.segment_clear(pt(0.0, 71.0), pt(100.0, 71.0)));
    }

    #[test]
    fn overlapping_grown_obstacles_block_their_union() {
        // two barns 3 m apart: their 2 m margins overlap in the gap
        let p = square_field_with(vec![
            poly(
                "a",
                &[(30.0, 40.0), (45.0, 40.0), (45.0, 60.0), (30.0, 60.0)],
            ),
            poly(
                "b",
                &[(48.0, 40.0), (60.0, 40.0), (60.0, 60.0), (48.0, 60.0)],
            ),
        ]);
        let w = World::new(&p).unwrap();
        // the middle of the gap is within 2 m of both
        assert!(!w.point_free(pt(46.5, 50.0)));
        // flying down the gap is blocked, around both is clear
        assert!(!w.segment_clear(pt(46.5, 20.0), pt(46.5, 80.0)));
        assert!(w.segment_clear(pt(20.0, 20.0), pt(20.0, 80.0)));
        let mut s = crate::plan::search::Search::default();
        let path = crate::plan::visibility::VisGraph::build(&w, 0.0)
            .shortest(&mut s, pt(46.5, 20.0), pt(46.5, 80.0))
            .unwrap();
        assert!(w.path_clear(&path));
        // round the outside of the union (x 28..62), not through the gap
        let swing = path.iter().map(|q| (q.x - 46.5).abs()).fold(0.0, f64::max);
        assert!(swing >= 15.5 - 1e-6, "{path:?}");
    }

    #[test]
    fn segments_leaving_a_non_convex_field_are_blocked() {
        let field = vec![
            pt(0.0, 0.0),
            pt(100.0, 0.0),
            pt(100.0, 100.0),
            pt(60.0, 100.0),
            pt(60.0, 40.0),
            pt(40.0, 40.0),
            pt(40.0, 100.0),
            pt(0.0, 100.0),
        ];
        let p = test_problem(field, pt(5.0, 5.0), &[(90.0, 90.0)], vec![]);
        let w = World::new(&p).unwrap();
        assert!(!w.segment_clear(pt(10.0, 90.0), pt(90.0, 90.0)));
        assert!(w.segment_clear(pt(10.0, 20.0), pt(90.0, 20.0)));
        // along the wall is inside
        assert!(w.segment_clear(pt(0.0, 0.0), pt(100.0, 0.0)));
        assert!(!w.point_free(pt(50.0, 50.0)));
        assert!(w.point_free(pt(40.0, 40.0)));
    }

    #[test]
    fn flown_path_clear_rejects_a_too_tight_corner() {
        let p = barn_problem();
        let w = World::new(&p).unwrap();
        // the exact shortest detour hugs the grown corners (1 mm outside them)
        let mut search = crate::plan::search::Search::default();
        let path = crate::plan::visibility::VisGraph::build(&w, 0.0)
            .shortest(&mut search, pt(30.0, 50.0), pt(70.0, 50.0))
            .unwrap();
        assert!(path.len() > 2);
        assert!(w.path_clear(&path), "the polyline itself is clear");
        assert!(
            !w.flown_path_clear(&path, 2.0),
            "rounding within 2 m cuts into the margin"
        );
        assert!(w.flown_path_clear(&path, 0.0));
        // corners 5 m out from the barn: the rounding is harmless
        let path = vec![
            pt(30.0, 50.0),
            pt(35.0, 65.0),
            pt(65.0, 65.0),
            pt(70.0, 50.0),
        ];
        assert!(w.flown_path_clear(&path, 2.0));
    }
}
