//! SVG path data (`d`) parser, f64 throughout, with elliptical arcs turned
//! into cubic Béziers at a caller-chosen tolerance.
//!
//! Why not usvg's path data: usvg (via svgtypes) converts arcs to cubics at a
//! fixed 0.1 user units, which is 0.1 mm in a millimetre-unit SVG, twice the
//! default flattening tolerance. Re-parsing `d` here lets an arc be as exact as
//! the job asks. Everything else (transforms, CSS, `<use>`) still comes from
//! usvg.
//!
//! Malformed data is an error with the byte offset in `d` (the SVG spec would
//! render up to the error; a robot should not silently draw half a path).

use kurbo::{Arc, BezPath, Point, SvgArc, Vec2};

/// A syntax error in path data.
#[derive(Debug, Clone, PartialEq)]
pub struct PathDataError {
    /// Byte offset in the attribute value.
    pub offset: usize,
    /// What was expected.
    pub message: String,
}

/// Parses `d` into a path in the element's local user units; arcs become
/// cubics within `arc_tolerance` (local units).
pub fn parse(d: &str, arc_tolerance: f64) -> Result<BezPath, PathDataError> {
    Parser::new(d, arc_tolerance).run()
}

struct Parser<'a> {
    text: &'a str,
    s: &'a [u8],
    pos: usize,
    arc_tolerance: f64,
    path: BezPath,
    current: Point,
    subpath_start: Point,
    /// Second control point of the last cubic / control of the last quad,
    /// for the smooth (S/T) commands.
    last_cubic_ctrl: Option<Point>,
    last_quad_ctrl: Option<Point>,
    /// A ClosePath was the last element: a drawing command must first move
    /// to the subpath start.
    needs_move: bool,
}

impl<'a> Parser<'a> {
    fn new(d: &'a str, arc_tolerance: f64) -> Self {
        Parser {
            text: d,
            s: d.as_bytes(),
            pos: 0,
            arc_tolerance,
            path: BezPath::new(),
            current: Point::ZERO,
            subpath_start: Point::ZERO,
            last_cubic_ctrl: None,
            last_quad_ctrl: None,
            needs_move: false,
        }
    }

    fn err<T>(&self, message: impl Into<String>) -> Result<T, PathDataError> {
        Err(PathDataError {
            offset: self.pos,
            message: message.into(),
        })
    }

    fn run(mut self) -> Result<BezPath, PathDataError> {
        self.skip_ws();
        if self.pos < self.s.len() && !matches!(self.s[self.pos], b'M' | b'm') {
            return self.err("path data must start with a moveto (M or m)");
        }
        let mut command = b'M';
        while self.skip_ws() {
            let c = self.s[self.pos];
            if c.is_ascii_alphabetic() {
                command = c;
                self.pos += 1;
                if matches!(c, b'Z' | b'z') {
                    self.close();
                    continue;
                }
            } else if matches!(command, b'Z' | b'z') {
                return self.err("expected a command letter after Z");
            }
            command = self.segment(command)?;
        }
        Ok(self.path)
    }

    /// Parses one segment's arguments; returns the command implied for the
    /// next bare argument list (moveto repeats as lineto).
    fn segment(&mut self, command: u8) -> Result<u8, PathDataError> {
        let rel = command.is_ascii_lowercase();
        let base = if rel { self.current } else { Point::ZERO };
        let at = |p: (f64, f64)| Point::new(base.x + p.0, base.y + p.1);
        match command.to_ascii_uppercase() {
            b'M' => {
                let p = at(self.pair()?);
                self.path.move_to(p);
                self.needs_move = false;
                self.current = p;
                self.subpath_start = p;
                self.clear_ctrl();
                return Ok(if rel { b'l' } else { b'L' });
            }
            b'L' => {
                let p = at(self.pair()?);
                self.line_to(p);
            }
            b'H' => {
                let x = self.number()? + if rel { self.current.x } else { 0.0 };
                self.line_to(Point::new(x, self.current.y));
            }
            b'V' => {
                let y = self.number()? + if rel { self.current.y } else { 0.0 };
                self.line_to(Point::new(self.current.x, y));
            }
            b'C' => {
                let (c1, c2, p) = (at(self.pair()?), at(self.pair()?), at(self.pair()?));
                self.cubic_to(c1, c2, p);
            }
            b'S' => {
                let c1 = reflect(self.last_cubic_ctrl, self.current);
                let (c2, p) = (at(self.pair()?), at(self.pair()?));
                self.cubic_to(c1, c2, p);
            }
            b'Q' => {
                let (c, p) = (at(self.pair()?), at(self.pair()?));
                self.quad_to(c, p);
            }
            b'T' => {
                let c = reflect(self.last_quad_ctrl, self.current);
                let p = at(self.pair()?);
                self.quad_to(c, p);
            }
            b'A' => {
                let (rx, ry) = (self.number()?, self.number()?);
                let rotation = self.number()?;
                let (large_arc, sweep) = (self.flag()?, self.flag()?);
                let p = at(self.pair()?);
                self.arc_to(SvgArc {
                    from: self.current,
                    to: p,
                    radii: Vec2::new(rx, ry),
                    x_rotation: rotation.to_radians(),
                    large_arc,
                    sweep,
                });
            }
            other => return self.err(format!("unknown path command '{}'", other as char)),
        }
        Ok(command)
    }

    fn clear_ctrl(&mut self) {
        self.last_cubic_ctrl = None;
        self.last_quad_ctrl = None;
    }

    fn ensure_moved(&mut self) {
        if self.needs_move {
            self.path.move_to(self.subpath_start);
            self.needs_move = false;
        }
    }

    fn line_to(&mut self, p: Point) {
        self.ensure_moved();
        self.path.line_to(p);
        self.current = p;
        self.clear_ctrl();
    }

    fn cubic_to(&mut self, c1: Point, c2: Point, p: Point) {
        self.ensure_moved();
        self.path.curve_to(c1, c2, p);
        self.current = p;
        self.last_cubic_ctrl = Some(c2);
        self.last_quad_ctrl = None;
    }

    fn quad_to(&mut self, c: Point, p: Point) {
        self.ensure_moved();
        self.path.quad_to(c, p);
        self.current = p;
        self.last_quad_ctrl = Some(c);
        self.last_cubic_ctrl = None;
    }

    /// SVG 2 F.6: zero radii make a straight line; equal end points omit the
    /// segment.
    fn arc_to(&mut self, arc: SvgArc) {
        self.ensure_moved();
        if arc.from == arc.to {
            return;
        }
        match Arc::from_svg_arc(&arc) {
            Some(exact) => exact.to_cubic_beziers(self.arc_tolerance, |c1, c2, p| {
                self.path.curve_to(c1, c2, p);
            }),
            None => self.path.line_to(arc.to),
        }
        self.current = arc.to;
        self.clear_ctrl();
    }

    fn close(&mut self) {
        if !self.needs_move && !self.path.elements().is_empty() {
            self.path.close_path();
        }
        self.current = self.subpath_start;
        self.needs_move = true;
        self.clear_ctrl();
    }

    /// Skips whitespace and commas; false at the end of the data.
    fn skip_ws(&mut self) -> bool {
        while self.pos < self.s.len()
            && matches!(
                self.s[self.pos],
                b' ' | b'\t' | b'\n' | b'\r' | b'\x0c' | b','
            )
        {
            self.pos += 1;
        }
        self.pos < self.s.len()
    }

    fn pair(&mut self) -> Result<(f64, f64), PathDataError> {
        Ok((self.number()?, self.number()?))
    }

    fn flag(&mut self) -> Result<bool, PathDataError> {
        self.skip_ws();
        match self.s.get(self.pos) {
            Some(b'0') => {
                self.pos += 1;
                Ok(false)
            }
            Some(b'1') => {
                self.pos += 1;
                Ok(true)
            }
            _ => self.err("expected an arc flag (0 or 1)"),
        }
    }

    /// An SVG number: sign, digits, optional fraction, optional exponent.
    fn number(&mut self) -> Result<f64, PathDataError> {
        if !self.skip_ws() {
            return self.err("expected a number, found the end of the path data");
        }
        let start = self.pos;
        let s = self.s;
        let mut i = self.pos;
        if matches!(s[i], b'+' | b'-') {
            i += 1;
        }
        let digits = |mut i: usize| {
            while i < s.len() && s[i].is_ascii_digit() {
                i += 1;
            }
            i
        };
        let int_end = digits(i);
        let mut end = int_end;
        if end < s.len() && s[end] == b'.' {
            end = digits(end + 1);
        }
        let mantissa_digits = (int_end - i) + end.saturating_sub(int_end + 1);
        if mantissa_digits == 0 {
            return self.err("expected a number");
        }
        if end < s.len() && matches!(s[end], b'e' | b'E') {
            let mut e = end + 1;
            if e < s.len() && matches!(s[e], b'+' | b'-') {
                e += 1;
            }
            let e_end = digits(e);
            // `1e` followed by a non-digit is `1` then a command `e`: not a
            // valid command either, so only accept complete exponents.
            if e_end > e {
                end = e_end;
            }
        }
        // Only ASCII was consumed, so these are char boundaries.
        let text = &self.text[start..end];
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => {
                self.pos = end;
                Ok(v)
            }
            _ => self.err(format!("'{text}' is not a finite number")),
        }
    }
}

fn reflect(ctrl: Option<Point>, current: Point) -> Point {
    match ctrl {
        Some(c) => current + (current - c),
        None => current,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use kurbo::PathEl;

    fn els(d: &str) -> Vec<PathEl> {
        parse(d, 1e-3).unwrap().elements().to_vec()
    }

    #[test]
    fn lines_relative_and_implicit() {
        let e = els("m1 2 3 4 h1 v-1 L 0 0 z");
        assert_eq!(
            e,
            vec![
                PathEl::MoveTo(Point::new(1.0, 2.0)),
                PathEl::LineTo(Point::new(4.0, 6.0)),
                PathEl::LineTo(Point::new(5.0, 6.0)),
                PathEl::LineTo(Point::new(5.0, 5.0)),
                PathEl::LineTo(Point::new(0.0, 0.0)),
                PathEl::ClosePath,
            ]
        );
    }

    #[test]
    fn compact_numbers_and_flags() {
        // `.5.5` is two numbers, `-1-1` too, arc flags need no separator.
        let e = els("M.5.5l-1-1a1 1 0 001 1");
        assert_eq!(e[0], PathEl::MoveTo(Point::new(0.5, 0.5)));
        assert_eq!(e[1], PathEl::LineTo(Point::new(-0.5, -0.5)));
        match e.last().unwrap() {
            PathEl::CurveTo(_, _, p) => assert!((*p - Point::new(0.5, 0.5)).hypot() < 1e-12),
            other => panic!("arc should end in a cubic, got {other:?}"),
        }
    }

    #[test]
    fn smooth_commands_reflect_controls() {
        let e = els("M0 0 C 0 1 1 1 1 0 S 2 -1 2 0 Q 3 1 4 0 T 6 0");
        assert_eq!(
            e[2],
            PathEl::CurveTo(
                Point::new(1.0, -1.0),
                Point::new(2.0, -1.0),
                Point::new(2.0, 0.0)
            )
        );
        assert_eq!(
            e[4],
            PathEl::QuadTo(Point::new(5.0, -1.0), Point::new(6.0, 0.0))
        );
    }

    #[test]
    fn drawing_after_close_restarts_at_subpath_start() {
        let e = els("M1 1 L2 1 Z l1 1");
        assert_eq!(e[3], PathEl::MoveTo(Point::new(1.0, 1.0)));
        assert_eq!(e[4], PathEl::LineTo(Point::new(2.0, 2.0)));
    }

    #[test]
    fn arc_points_lie_on_the_circle() {
        let path = parse("M 10 0 A 10 10 0 1 1 -10 0 A 10 10 0 1 1 10 0", 1e-4).unwrap();
        let mut worst: f64 = 0.0;
        kurbo::flatten(path.elements().iter().copied(), 1e-4, |el| {
            if let PathEl::LineTo(p) | PathEl::MoveTo(p) = el {
                worst = worst.max((p.to_vec2().hypot() - 10.0).abs());
            }
        });
        assert!(worst < 2e-4, "worst radial error {worst}");
    }

    #[test]
    fn errors_carry_offsets() {
        let e = parse("M 0 0 L 1 x", 0.1).unwrap_err();
        assert_eq!(e.offset, 10);
        let e = parse("L 0 0", 0.1).unwrap_err();
        assert_eq!(e.offset, 0);
        let e = parse("M 0 0 A 1 1 0 2 0 1 1", 0.1).unwrap_err();
        assert!(e.message.contains("flag"), "{e:?}");
        let e = parse("M 0 0 L 1", 0.1).unwrap_err();
        assert!(e.message.contains("end"), "{e:?}");
    }

    #[test]
    fn degenerate_arcs() {
        // Zero radius: a line. Same end points: omitted.
        let e = els("M0 0 A 0 5 0 0 1 3 4 A 1 1 0 0 1 3 4");
        assert_eq!(
            e,
            vec![
                PathEl::MoveTo(Point::ZERO),
                PathEl::LineTo(Point::new(3.0, 4.0))
            ]
        );
    }
}
