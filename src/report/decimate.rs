//! Min/max decimation per column: the one routine that thins long traces for
//! the SVG plots and the TUI's scope.
//!
//! Taking every n-th point of a signal aliases: a 3.59 Hz vibration sampled
//! into 800 columns over 790 s shows slow beats and flat stretches that are
//! not there. Instead, the x range is cut into columns (one per pixel) and
//! each column keeps the first, lowest, highest and last of its samples, in
//! the order they came. A polyline through those points goes through every
//! extreme, so the drawn envelope is the one the full signal would draw at
//! that resolution (the method of oscilloscopes' "peak detect" mode and of
//! plotting libraries' min/max downsampling).
//!
//! [`Decimator`] takes samples one at a time in fixed memory (room for one
//! small record per column allocated up front, each written when a sample
//! first reaches it):
//!
//! - [`Decimator::with_range`]: a fixed x range, e.g. the scope's time window
//!   or a plot's pixel columns; samples outside it are counted and dropped.
//! - [`Decimator::growing`]: a range that starts at the first sample and
//!   doubles its column width whenever a sample falls beyond the last column,
//!   merging columns in pairs. Merging first/min/max/last is exact, so a run
//!   of unknown length ends with the same columns as if their width had been
//!   known from the start (the headless traces use this).
//!
//! [`decimate_sorted`] applies the same to an x-sorted slice.
//!
//! Samples with a non-finite y mark a gap: the output has a `(x, NaN)` point
//! there, which the plots draw as a break in the line, and neither side is
//! joined across it. Within one column a gap is placed before the column's
//! points (when it came before all of them) or after them. Samples with a
//! non-finite x cannot be placed; they are counted in
//! [`Decimator::dropped`].

/// One column's summary. Points are (x, y); `first` ≤ `min`/`max` ≤ `last`
/// in arrival order. A column takes 72 bytes on 64-bit targets, so 4096
/// columns take 295 kB.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Column {
    pub first: (f64, f64),
    pub min: (f64, f64),
    pub max: (f64, f64),
    pub last: (f64, f64),
    /// Finite samples summarised.
    pub count: u32,
    /// A gap (non-finite y) came before `first`.
    pub gap_before: bool,
    /// A gap came after `first`.
    pub gap_after: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Cell {
    Empty,
    /// Only gaps so far.
    Gap,
    Data(Column),
}

/// No column cached: no x is ≥ +∞ (and equality still holds, unlike with NaN).
const NO_COLUMN: (usize, f64, f64) = (0, f64::INFINITY, f64::NEG_INFINITY);

/// Streaming min/max decimation into a fixed number of columns. Column k
/// covers `[x_lo + k·w, x_lo + (k+1)·w)` for width w (the last column of a
/// fixed range also takes its right edge).
#[derive(Debug, Clone)]
pub struct Decimator {
    /// Columns `0..cells.len()`, the rest empty: room for every column is
    /// allocated at once, and a column's memory is first written when a
    /// sample reaches it (a run that ends early touches only what it used).
    cells: Vec<Cell>,
    /// Number of columns (fixed at creation).
    columns: usize,
    /// x of the left edge of column 0; `None` until the first sample when growing.
    origin: Option<f64>,
    width: f64,
    /// A growing decimator's width before any doubling.
    initial_width: f64,
    growing: bool,
    dropped: u64,
    /// The column last written and its edges [lo, hi), or [`NO_COLUMN`].
    current: (usize, f64, f64),
}

impl Decimator {
    /// `columns` columns spanning `[x_lo, x_hi]`. A degenerate range (not
    /// finite, or `x_hi ≤ x_lo`) accepts no samples.
    pub fn with_range(x_lo: f64, x_hi: f64, columns: usize) -> Decimator {
        let columns = columns.max(1);
        let width = (x_hi - x_lo) / columns as f64;
        let ok = x_lo.is_finite() && width.is_finite() && width > 0.0;
        Decimator {
            cells: Vec::with_capacity(columns),
            columns,
            origin: ok.then_some(x_lo),
            width: if ok { width } else { 0.0 },
            initial_width: 0.0,
            growing: false,
            dropped: 0,
            current: NO_COLUMN,
        }
    }

    /// `columns` columns of `initial_width` from the first sample's x, the
    /// width doubling as often as the samples need. `initial_width` should be
    /// about the sample interval; a non-positive one is taken as 1e-9.
    pub fn growing(columns: usize, initial_width: f64) -> Decimator {
        let columns = columns.max(2);
        let width = if initial_width.is_finite() && initial_width > 0.0 { initial_width } else { 1e-9 };
        Decimator {
            cells: Vec::with_capacity(columns),
            columns,
            origin: None,
            width,
            initial_width: width,
            growing: true,
            dropped: 0,
            current: NO_COLUMN,
        }
    }

    /// [`Decimator::growing`] that starts wide: at `initial_width·2^m` for
    /// the first m whose columns span more than `least_span` (with a
    /// relative margin of 1e-9). When the samples do span at least
    /// `least_span`, a plain growing decimator would have to double past
    /// every narrower width (its columns would not reach the last sample),
    /// so it ends at this width or a wider one, and the columns end exactly
    /// the same (edges `origin + k·w` with w a power-of-two multiple of
    /// `initial_width` are the same numbers, and merging is exact): without
    /// the merges and the column changes of the narrow start.
    pub fn growing_over(columns: usize, initial_width: f64, least_span: f64) -> Decimator {
        let mut d = Decimator::growing(columns, initial_width);
        let n = d.columns as f64;
        while least_span.is_finite() && d.width * n * (1.0 + 1e-9) <= least_span {
            d.width *= 2.0;
        }
        // `clear` returns to this width.
        d.initial_width = d.width;
        d
    }

    /// Number of columns (fixed at creation).
    pub fn columns(&self) -> usize {
        self.columns
    }

    /// Current column width in x units.
    pub fn column_width(&self) -> f64 {
        self.width
    }

    /// Samples that could not be placed: non-finite x, or outside a fixed range.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Forget every sample; a growing decimator also forgets its origin and
    /// returns to the width it started at.
    pub fn clear(&mut self) {
        self.cells.clear();
        if self.growing {
            self.origin = None;
            self.width = self.initial_width;
        }
        self.dropped = 0;
        self.current = NO_COLUMN;
    }

    /// Add one sample. x should not decrease (a time); a sample earlier than
    /// the first column is dropped, one in an earlier column joins it.
    pub fn push(&mut self, x: f64, y: f64) {
        if !x.is_finite() {
            self.dropped += 1;
            return;
        }
        // Most samples land in the column of the one before: two comparisons.
        let k = if x >= self.current.1 && x < self.current.2 {
            self.current.0
        } else if let Some((k, hi)) = self.next_column(x) {
            // The next most common case: x has moved on to the next column.
            self.current = (k, self.current.2, hi);
            k
        } else {
            let origin = match self.origin {
                Some(o) => o,
                None if self.growing => {
                    self.origin = Some(x);
                    x
                }
                None => {
                    self.dropped += 1;
                    return;
                }
            };
            let Some(k) = self.column_of(origin, x) else {
                self.dropped += 1;
                return;
            };
            self.current = (k, self.edge(origin, k), self.edge(origin, k + 1));
            k
        };
        self.record(k, x, y);
    }

    /// Add one sample to each of two decimators that have seen the same x
    /// values (the same columns): the same result as `a.push(x, ya)` and
    /// `b.push(x, yb)`, with the column looked up once when x falls in the
    /// column of the sample before (nearly always).
    #[inline]
    pub fn push_pair(a: &mut Decimator, b: &mut Decimator, x: f64, ya: f64, yb: f64) {
        if x >= a.current.1 && x < a.current.2 && a.current == b.current {
            // b would take its fast path with the same column: x lies in
            // b's cached column too, whose finite edges make x finite.
            let k = a.current.0;
            a.record(k, x, ya);
            b.record(k, x, yb);
        } else if let Some((k, hi)) = a.next_column(x).filter(|_| a.same_columns(b)) {
            // The next most common case, x moved on to the next column: the
            // same origin, width and cached column give b the same one.
            a.current = (k, a.current.2, hi);
            b.current = a.current;
            a.record(k, x, ya);
            b.record(k, x, yb);
        } else {
            a.push(x, ya);
            b.push(x, yb);
        }
    }

    /// Whether `other` has the same columns and cached column (its
    /// [`Self::next_column`] gives the same answer for any x).
    #[inline]
    fn same_columns(&self, other: &Decimator) -> bool {
        self.current == other.current
            && self.origin == other.origin
            && self.width == other.width
            && self.columns == other.columns
    }

    /// The sample (x, y) into column `k`.
    #[inline]
    fn record(&mut self, k: usize, x: f64, y: f64) {
        if k >= self.cells.len() {
            self.cells.resize(k + 1, Cell::Empty);
        }
        let cell = &mut self.cells[k];
        if !y.is_finite() {
            match cell {
                Cell::Empty => *cell = Cell::Gap,
                Cell::Gap => {}
                Cell::Data(c) => c.gap_after = true,
            }
            return;
        }
        match cell {
            Cell::Empty | Cell::Gap => {
                let gap_before = matches!(cell, Cell::Gap);
                *cell = Cell::Data(Column {
                    first: (x, y),
                    min: (x, y),
                    max: (x, y),
                    last: (x, y),
                    count: 1,
                    gap_before,
                    gap_after: false,
                });
            }
            Cell::Data(c) => c.add(x, y),
        }
    }

    /// The column after the cached one and its right edge, if x lies in it
    /// (the column [`Self::column_of`] would give: the only one whose edges
    /// hold x, its left edge the cached column's right edge).
    #[inline]
    fn next_column(&self, x: f64) -> Option<(usize, f64)> {
        let (k, lo, hi) = self.current;
        let origin = self.origin?;
        let next = k + 1;
        if lo < hi && x >= hi && next < self.columns {
            let next_hi = self.edge(origin, next + 1);
            (x < next_hi).then_some((next, next_hi))
        } else {
            None
        }
    }

    /// The column of `x`, growing the columns if needed; `None` if it cannot be placed.
    fn column_of(&mut self, origin: f64, x: f64) -> Option<usize> {
        if x < origin {
            return None;
        }
        let n = self.columns;
        let mut k = self.nominal_column(origin, x);
        if !self.growing {
            // The right edge belongs to the last column.
            if k >= n {
                return (x - self.edge(origin, n) <= 1e-9 * self.width).then_some(n - 1);
            }
            return Some(k);
        }
        while k >= n {
            self.merge_pairs();
            k = self.nominal_column(origin, x);
        }
        Some(k)
    }

    /// The k with edge(k) ≤ x < edge(k + 1), for x ≥ origin: the quotient,
    /// corrected where it rounds across an edge.
    fn nominal_column(&self, origin: f64, x: f64) -> usize {
        let mut k = ((x - origin) / self.width).floor().max(0.0) as usize;
        if k > 0 && x < self.edge(origin, k) {
            k -= 1;
        } else if x >= self.edge(origin, k + 1) {
            k += 1;
        }
        k
    }

    /// Left edge of column k: columns are [edge(k), edge(k + 1)).
    fn edge(&self, origin: f64, k: usize) -> f64 {
        origin + k as f64 * self.width
    }

    /// Halve the resolution: columns 2i and 2i+1 become column i.
    fn merge_pairs(&mut self) {
        let n = self.cells.len();
        for i in 0..n.div_ceil(2) {
            let a = self.cells[2 * i];
            let b = if 2 * i + 1 < n { self.cells[2 * i + 1] } else { Cell::Empty };
            self.cells[i] = merge(a, b);
        }
        // The columns past those written are empty, as they always are.
        self.cells.truncate(n.div_ceil(2));
        self.width *= 2.0;
        self.current = NO_COLUMN;
    }

    /// The columns holding samples or gaps, left to right, with their x span.
    pub fn column_summaries(&self) -> impl Iterator<Item = (f64, f64, Option<Column>)> + '_ {
        let origin = self.origin.unwrap_or(0.0);
        self.cells.iter().enumerate().filter_map(move |(k, c)| {
            let lo = origin + self.width * k as f64;
            let hi = lo + self.width;
            match c {
                Cell::Empty => None,
                Cell::Gap => Some((lo, hi, None)),
                Cell::Data(c) => Some((lo, hi, Some(*c))),
            }
        })
    }

    /// The decimated polyline: per column its first, min, max and last
    /// samples in arrival order (duplicates once), with `(x, NaN)` at gaps.
    pub fn points(&self) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        self.extend_points(&mut out);
        out
    }

    /// [`Decimator::points`] appended to `out` (no allocation if it has room).
    pub fn extend_points(&self, out: &mut Vec<(f64, f64)>) {
        let origin = self.origin.unwrap_or(0.0);
        let mut gap_pending = false;
        for (k, c) in self.cells.iter().enumerate() {
            match c {
                Cell::Empty => {}
                Cell::Gap => gap_pending = true,
                Cell::Data(c) => {
                    if (gap_pending || c.gap_before) && !ends_in_break(out) {
                        let x = c.first.0.min(origin + self.width * k as f64);
                        out.push((x, f64::NAN));
                    }
                    gap_pending = false;
                    // In arrival order, which for non-decreasing x is x order
                    // (a stable sort keeps first before min/max before last).
                    let mut keep = [c.first, c.min, c.max, c.last];
                    keep.sort_by(|a, b| a.0.total_cmp(&b.0));
                    for (i, p) in keep.iter().enumerate() {
                        if i == 0 || *p != keep[i - 1] {
                            out.push(*p);
                        }
                    }
                    if c.gap_after {
                        out.push((c.last.0, f64::NAN));
                    }
                }
            }
        }
    }
}

impl Decimator {
    /// The columns up to the last one that is not empty.
    fn written(&self) -> &[Cell] {
        let end = self.cells.iter().rposition(|c| *c != Cell::Empty).map_or(0, |i| i + 1);
        &self.cells[..end]
    }
}

impl PartialEq for Decimator {
    /// Equal columns (a column not written yet is an empty one) and state.
    fn eq(&self, other: &Self) -> bool {
        (self.columns, self.origin, self.width, self.initial_width, self.growing, self.dropped, self.current)
            == (
                other.columns,
                other.origin,
                other.width,
                other.initial_width,
                other.growing,
                other.dropped,
                other.current,
            )
            && self.written() == other.written()
    }
}

fn ends_in_break(out: &[(f64, f64)]) -> bool {
    out.last().is_some_and(|p| p.1.is_nan())
}

fn merge(a: Cell, b: Cell) -> Cell {
    match (a, b) {
        (Cell::Empty, x) | (x, Cell::Empty) => x,
        (Cell::Gap, Cell::Gap) => Cell::Gap,
        (Cell::Gap, Cell::Data(mut c)) => {
            c.gap_before = true;
            Cell::Data(c)
        }
        (Cell::Data(mut c), Cell::Gap) => {
            c.gap_after = true;
            Cell::Data(c)
        }
        (Cell::Data(a), Cell::Data(b)) => {
            let mut m = a;
            if b.min.1 < a.min.1 {
                m.min = b.min;
            }
            if b.max.1 > a.max.1 {
                m.max = b.max;
            }
            m.last = b.last;
            m.count = a.count.saturating_add(b.count);
            m.gap_after = a.gap_after || b.gap_before || b.gap_after;
            Cell::Data(m)
        }
    }
}

/// Two growing decimators fed the same x with one y each (a trace's two
/// signals over time), the column being filled kept aside: a sample that
/// falls in it with both y finite costs two comparisons per signal, and the
/// column is written back when x moves on. The columns are exactly those of
/// [`Decimator::push_pair`] on the two decimators.
#[derive(Debug, Clone)]
pub struct DecimatorPair {
    a: Decimator,
    b: Decimator,
    open: Option<OpenColumn>,
}

/// Column `k`, spanning [lo, hi), of both decimators while it is filled.
#[derive(Debug, Clone, Copy)]
struct OpenColumn {
    k: usize,
    lo: f64,
    hi: f64,
    a: Column,
    b: Column,
}

impl Column {
    /// A finite sample into a column that has data (ties keep the earlier
    /// sample): what [`Decimator::record`] and an open column of
    /// [`DecimatorPair`] do.
    #[inline]
    fn add(&mut self, x: f64, y: f64) {
        if y < self.min.1 {
            self.min = (x, y);
        }
        if y > self.max.1 {
            self.max = (x, y);
        }
        self.last = (x, y);
        self.count = self.count.saturating_add(1);
    }
}

impl DecimatorPair {
    /// [`Decimator::growing_over`] twice.
    pub fn growing_over(columns: usize, initial_width: f64, least_span: f64) -> DecimatorPair {
        let a = Decimator::growing_over(columns, initial_width, least_span);
        DecimatorPair { b: a.clone(), a, open: None }
    }

    /// One sample: `ya` to the first decimator, `yb` to the second.
    #[inline]
    pub fn push(&mut self, x: f64, ya: f64, yb: f64) {
        if let Some(o) = &mut self.open {
            if x >= o.lo && x < o.hi && ya.is_finite() && yb.is_finite() {
                o.a.add(x, ya);
                o.b.add(x, yb);
                return;
            }
        }
        self.push_into_cells(x, ya, yb);
    }

    /// Write the open column back, push through the decimators, and open
    /// the column the sample went to when both now hold data there.
    #[cold]
    fn push_into_cells(&mut self, x: f64, ya: f64, yb: f64) {
        self.close();
        Decimator::push_pair(&mut self.a, &mut self.b, x, ya, yb);
        let (k, lo, hi) = self.a.current;
        if self.a.same_columns(&self.b) && lo < hi {
            if let (Some(Cell::Data(a)), Some(Cell::Data(b))) = (self.a.cells.get(k), self.b.cells.get(k)) {
                self.open = Some(OpenColumn { k, lo, hi, a: *a, b: *b });
            }
        }
    }

    /// Write the open column back into both decimators (reading them
    /// afterwards copies nothing).
    pub fn close(&mut self) {
        if let Some(o) = self.open.take() {
            self.a.cells[o.k] = Cell::Data(o.a);
            self.b.cells[o.k] = Cell::Data(o.b);
        }
    }

    /// The two decimators with every sample in their columns.
    pub fn decimators(&self) -> (Decimator, Decimator) {
        let mut whole = self.clone();
        whole.close();
        (whole.a, whole.b)
    }

    /// The first decimator's [`Decimator::points`], open column included.
    pub fn points_a(&self) -> Vec<(f64, f64)> {
        match self.open {
            None => self.a.points(),
            Some(_) => self.decimators().0.points(),
        }
    }

    /// The second decimator's [`Decimator::points`], open column included.
    pub fn points_b(&self) -> Vec<(f64, f64)> {
        match self.open {
            None => self.b.points(),
            Some(_) => self.decimators().1.points(),
        }
    }

    /// Whether no sample (nor gap) was pushed.
    pub fn is_empty(&self) -> bool {
        self.open.is_none() && self.a.column_summaries().next().is_none()
    }
}

impl PartialEq for DecimatorPair {
    /// Equal when their decimators are, whichever column each keeps open.
    fn eq(&self, other: &Self) -> bool {
        self.decimators() == other.decimators()
    }
}

/// Min/max decimation of an x-sorted slice into `columns` columns over
/// `[x_lo, x_hi]`. Points left of the range are reduced to the last of them
/// and points right of it to the first, so a line clipped at the edges still
/// reaches them. A slice that is not sorted by x, or already has at most four
/// points per column, is returned unchanged. Non-finite y become gaps
/// (`(x, NaN)`); points with non-finite x are left out.
pub fn decimate_sorted(points: &[(f64, f64)], x_lo: f64, x_hi: f64, columns: usize) -> Vec<(f64, f64)> {
    let finite_x: Vec<(f64, f64)>;
    let points = if points.iter().all(|p| p.0.is_finite()) {
        points
    } else {
        finite_x = points.iter().copied().filter(|p| p.0.is_finite()).collect();
        &finite_x
    };
    let sorted = points.windows(2).all(|w| w[1].0 >= w[0].0);
    let range_ok = x_lo.is_finite() && x_hi.is_finite() && x_hi > x_lo;
    if !sorted || points.len() <= 4 * columns.max(1) || !range_ok {
        return points.to_vec();
    }
    let start = points.partition_point(|p| p.0 < x_lo);
    let end = points.partition_point(|p| p.0 <= x_hi);
    let mut d = Decimator::with_range(x_lo, x_hi, columns);
    for &(x, y) in &points[start..end] {
        d.push(x, y);
    }
    let mut out = Vec::with_capacity(4 * columns + 2);
    if start > 0 {
        out.push(points[start - 1]);
    }
    d.extend_points(&mut out);
    if end < points.len() {
        out.push(points[end]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn written(d: &Decimator) -> &[Cell] {
        d.written()
    }

    #[test]
    fn the_next_column_shortcut_places_samples_where_the_lookup_does() {
        // Steps of a third, a whole and two widths, backwards, onto edges and
        // through doublings (growing) or off the right end (fixed): the same
        // decimator as one that looks every column up from scratch.
        for mut fast in [Decimator::growing(16, 0.01), Decimator::with_range(0.0, 0.16, 16)] {
            let mut slow = fast.clone();
            let mut x: f64 = 0.0;
            for i in 0..2000u32 {
                let step = [0.01 / 3.0, 0.01, 0.02, -0.005, 0.0][(i % 7 % 5) as usize];
                x = (x + step).max(0.0);
                let y = f64::from(i).sin();
                slow.current = NO_COLUMN;
                slow.push(x, y);
                let hit = fast.next_column(x).is_some();
                fast.push(x, y);
                assert_eq!(written(&fast), written(&slow), "sample {i} at {x}, shortcut {hit}");
                assert_eq!((fast.width, fast.dropped), (slow.width, slow.dropped));
            }
            assert!(fast.points().len() > 16);
        }
    }

    #[test]
    fn a_pair_push_is_two_single_pushes() {
        // A growing pair through several doublings, with gaps in one signal
        // only and a non-finite x: the same columns as pushed one by one.
        let (mut a, mut b) = (Decimator::growing(16, 1e-3), Decimator::growing(16, 1e-3));
        let (mut a1, mut b1) = (a.clone(), b.clone());
        for i in 0..1000 {
            let x = if i == 500 { f64::NAN } else { i as f64 * 1e-3 };
            let ya = (i as f64 * 0.37).sin();
            let yb = if i % 97 == 0 { f64::NAN } else { (i as f64 * 0.11).cos() };
            Decimator::push_pair(&mut a, &mut b, x, ya, yb);
            a1.push(x, ya);
            b1.push(x, yb);
        }
        assert_eq!((&a, &b), (&a1, &b1));
        assert!(a.column_width() >= 0.064, "grew: {}", a.column_width());
        assert_eq!(a.dropped(), 1);
        // Decimators with different columns (a fixed range): still as one by one.
        let (mut c, mut d) = (Decimator::with_range(0.0, 1.0, 10), Decimator::growing(10, 0.01));
        let (mut c1, mut d1) = (c.clone(), d.clone());
        for i in 0..300 {
            let x = i as f64 * 0.005;
            Decimator::push_pair(&mut c, &mut d, x, x, -x);
            c1.push(x, x);
            d1.push(x, -x);
        }
        assert_eq!((c, d), (c1, d1));
    }

    #[test]
    fn a_pair_with_its_column_aside_is_two_decimators() {
        // Growing through doublings, gaps in either signal, a non-finite x,
        // an x that goes back a column, and reads in the middle of a column.
        let mut pair = DecimatorPair::growing_over(16, 1e-3, 0.0);
        let (mut a, mut b) = (Decimator::growing(16, 1e-3), Decimator::growing(16, 1e-3));
        for i in 0..3000 {
            let x = match i {
                500 => f64::NAN,
                900 => 0.85,
                _ => i as f64 * 1e-3,
            };
            let ya = if i % 89 == 0 { f64::NAN } else { (i as f64 * 0.37).sin() };
            let yb = if i % 97 == 0 { f64::INFINITY } else { (i as f64 * 0.11).cos() };
            pair.push(x, ya, yb);
            Decimator::push_pair(&mut a, &mut b, x, ya, yb);
            if i % 250 == 7 {
                assert_eq!(pair.decimators(), (a.clone(), b.clone()), "sample {i}");
                assert!(pair.open.is_some() || i < 16, "the column is kept aside");
            }
        }
        assert!(a.column_width() >= 0.128, "grew: {}", a.column_width());
        assert_eq!(pair.decimators(), (a.clone(), b.clone()));
        let bits = |p: Vec<(f64, f64)>| p.iter().map(|(x, y)| (x.to_bits(), y.to_bits())).collect::<Vec<_>>();
        assert_eq!(bits(pair.points_a()), bits(a.points()));
        pair.close();
        assert!(pair.open.is_none());
        assert_eq!(bits(pair.points_b()), bits(b.points()));
        assert!(!pair.is_empty() && DecimatorPair::growing_over(4, 1.0, 0.0).is_empty());
    }

    #[test]
    fn starting_wide_ends_with_the_same_columns() {
        // 1500 Hz samples for 50 s into 64 columns, with gaps: a plain growing
        // decimator doubles from 1/1500 s to 2^11/1500 s (64·1024/1500 =
        // 43.7 s < 50 s ≤ 64·2048/1500 = 87.4 s). Started at any width its
        // run passes through, the columns end the same; a `least_span` of
        // 49 s starts at 2^11/1500 already (43.7 s ≤ 49 s < 87.4 s).
        let dt = 1.0 / 1500.0;
        let push_all = |d: &mut Decimator, e: &mut Decimator| {
            for i in 1..=75_000u32 {
                let x = f64::from(i) * dt;
                let y = if i % 9973 == 0 { f64::NAN } else { (f64::from(i) * 0.015).sin() };
                Decimator::push_pair(d, e, x, y, -y);
            }
        };
        let (mut plain, mut plain_b) = (Decimator::growing(64, dt), Decimator::growing(64, dt));
        push_all(&mut plain, &mut plain_b);
        assert_eq!(plain.column_width(), 2048.0 * dt);
        for least_span in [0.0, 1.0, 21.0, 43.0, 49.0, 50.0 - 2.0 * dt] {
            let mut wide = Decimator::growing_over(64, dt, least_span);
            let mut wide_b = wide.clone();
            assert!(wide.column_width() / 2.0 * 64.0 <= least_span.max(32.0 * dt));
            assert!(wide.column_width() <= plain.column_width());
            push_all(&mut wide, &mut wide_b);
            assert_eq!(written(&wide), written(&plain), "least span {least_span}");
            assert_eq!(written(&wide_b), written(&plain_b), "least span {least_span}");
            let bits = |d: &Decimator| {
                d.points().iter().map(|(x, y)| (x.to_bits(), y.to_bits())).collect::<Vec<_>>()
            };
            assert_eq!(bits(&wide), bits(&plain), "the gaps' NaN too");
        }
        assert_eq!(Decimator::growing_over(64, dt, 49.0).column_width(), 2048.0 * dt);
        assert_eq!(Decimator::growing_over(64, dt, 43.0).column_width(), 1024.0 * dt);
        // A bound longer than the samples turn out to be gives wider columns
        // (64·4096/1500 = 174.8 s ≤ 200 s < 349.5 s).
        let mut too_wide = Decimator::growing_over(64, dt, 200.0);
        let mut too_wide_b = too_wide.clone();
        push_all(&mut too_wide, &mut too_wide_b);
        assert_eq!(too_wide.column_width(), 8192.0 * dt);
    }

    #[test]
    fn merging_keeps_order_and_extremes() {
        // Two columns of width 1 then a sample at x = 2.5 forces width 2:
        // samples 0..4 in order with the max at x = 0.5 and the min at x = 1.5.
        let mut d = Decimator::growing(2, 1.0);
        for (x, y) in [(0.0, 0.0), (0.5, 3.0), (1.0, 1.0), (1.5, -2.0), (2.5, 7.0)] {
            d.push(x, y);
        }
        assert_eq!(d.column_width(), 2.0);
        assert_eq!(d.points(), [(0.0, 0.0), (0.5, 3.0), (1.5, -2.0), (2.5, 7.0)]);
    }

    #[test]
    fn a_cell_is_small() {
        assert!(std::mem::size_of::<Cell>() <= 80, "{} bytes", std::mem::size_of::<Cell>());
    }

    #[test]
    fn gaps_become_breaks() {
        let mut d = Decimator::with_range(0.0, 4.0, 4);
        d.push(0.5, 1.0);
        d.push(1.5, f64::NAN);
        d.push(2.5, 2.0);
        let p = d.points();
        assert_eq!(p.len(), 3);
        assert!(p[1].1.is_nan() && p[0] == (0.5, 1.0) && p[2] == (2.5, 2.0));
    }
}
