//! Euler–Bernoulli finite elements for the stepped clamped-free link with its
//! tip mass: the mode shapes, natural frequencies and modal integrals behind
//! Eqs 9–12 of the paper.
//!
//! The paper's Eq 1 is a continuous beam whose `EI(y)` and `ρA(y)` step at the
//! patch edges (Eqs 2–3) and which carries the camera at the tip. Solving it in
//! closed form over five or more segments is awkward; Hermite cubic elements
//! (two dof per node, `w` and `w'`) with the consistent mass matrix handle the
//! steps exactly when the mesh has a node at every step, and a few tens of
//! elements converge far below 0.1 % (docs/model.md §1).
//!
//! What is done differently from the paper:
//!
//! - **Section over a patch pair** (Eq 2). Read literally, Eq 2 adds each
//!   patch's second moment about its own centroid, which leaves the section
//!   far too soft. A patch on each face makes a three-layer sandwich about the
//!   link's mid-plane: `ΔEI = 2·E_p·W_p·((h/2 + h_p)³ − (h/2)³)/3` and
//!   `ΔρA = 2·ρ_p·W_p·h_p` over the patch's overall span (docs/model.md §1).
//! - **Tip mass** enters as `+Mt δ(y − L)` (Eq 1 prints `−`): a lumped
//!   translational mass on the last node.
//! - **Stiffness** is assembled from `∫ EI φ''² dy`, which is Eq 10's stiffness
//!   for a stepped `EI(y)` without its delta functions, and `ρA(y)` stays inside
//!   every integral (Eqs 9–12 pull it out, wrongly for a stepped section).
//!
//! The eigenproblem `K φ = ω² M φ` is solved as `L⁻¹ M L⁻ᵀ x = (1/ω²) x` with
//! `K = L Lᵀ`: the lowest modes are then the largest eigenvalues of a symmetric
//! matrix and keep full relative accuracy, however stiff the highest element
//! modes are. Modes are mass-normalised (`∫ρAφ² dy + Mt φ(L)² = 1`, i.e.
//! `φᵀ M φ = 1`) and signed so that `φ(L) > 0`.

use nalgebra::{Cholesky, DMatrix, DVector, SymmetricEigen};

use crate::profile::{Link, Patch};

/// The largest mesh accepted: the eigenproblem is dense, and far beyond this
/// the solve takes minutes while the frequencies stopped changing long before.
pub const MAX_ELEMENTS: usize = 500;

/// Why a beam could not be meshed, solved or evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FeError {
    #[error("beam length {0} m must be positive and finite")]
    Length(f64),
    #[error("tip mass {0} kg must be zero or positive")]
    TipMass(f64),
    #[error("tip rotary inertia {0} kg·m² must be zero or positive")]
    TipInertia(f64),
    #[error(
        "section at y = {y_m} m has EI = {bending_stiffness_n_m2} N·m² and ρA = {mass_per_length_kg_m} kg/m; \
         both must be positive (check the link and patch dimensions, moduli and densities)"
    )]
    Section { y_m: f64, bending_stiffness_n_m2: f64, mass_per_length_kg_m: f64 },
    #[error("{what} [{start_m}, {end_m}] m must lie inside the beam [0, {length_m}] m with start < end")]
    Span { what: &'static str, start_m: f64, end_m: f64, length_m: f64 },
    #[error("{0} elements requested: use 1 to {MAX_ELEMENTS} (a few tens converge)")]
    Elements(usize),
    #[error(
        "{requested} modes requested but the mesh has only {available} degrees of freedom; use more elements"
    )]
    TooManyModes { requested: usize, available: usize },
    #[error("0 modes requested: keep at least the first mode")]
    NoModes,
    #[error("mode index {index} asked for but only {available} modes were solved")]
    NoSuchMode { index: usize, available: usize },
    #[error("y = {y_m} m is outside the beam [0, {length_m}] m")]
    OutsideBeam { y_m: f64, length_m: f64 },
    #[error("stiffness scale {0} must be positive and finite")]
    StiffnessScale(f64),
    #[error("the {0} matrix is not positive definite (is the beam clamped and every section positive?)")]
    NotPositiveDefinite(&'static str),
    #[error("the symmetric eigensolver did not converge")]
    EigenNoConvergence,
}

/// Bending stiffness and mass per length added to the bare link over
/// `[start_m, end_m]` (e.g. a bonded patch pair).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionAddition {
    pub start_m: f64,
    pub end_m: f64,
    /// ΔEI, N·m².
    pub bending_stiffness_n_m2: f64,
    /// ΔρA, kg/m.
    pub mass_per_length_kg_m: f64,
}

/// A clamped-free beam: a uniform base section, additions over spans, a tip
/// mass, and positions where the mesh must have a node (e.g. the electroded
/// edges of a patch, where the couplings read the slope).
#[derive(Debug, Clone, PartialEq)]
pub struct BeamLayout {
    pub length_m: f64,
    /// EI of the bare link, N·m².
    pub bending_stiffness_n_m2: f64,
    /// ρA of the bare link, kg/m.
    pub mass_per_length_kg_m: f64,
    pub tip_mass_kg: f64,
    /// Rotary inertia of the tip mass on the tip's rotation dof, kg·m².
    pub tip_inertia_kg_m2: f64,
    pub additions: Vec<SectionAddition>,
    pub required_nodes_m: Vec<f64>,
}

impl BeamLayout {
    /// A uniform beam with no additions.
    pub fn uniform(
        length_m: f64,
        bending_stiffness_n_m2: f64,
        mass_per_length_kg_m: f64,
        tip_mass_kg: f64,
    ) -> Self {
        Self {
            length_m,
            bending_stiffness_n_m2,
            mass_per_length_kg_m,
            tip_mass_kg,
            tip_inertia_kg_m2: 0.0,
            additions: Vec::new(),
            required_nodes_m: Vec::new(),
        }
    }

    /// Gives the tip mass a rotary inertia `j`, kg·m² (on the tip node's
    /// rotation: `J θ̈(L)` in the moment balance at the free end).
    pub fn with_tip_inertia(mut self, j: f64) -> Self {
        self.tip_inertia_kg_m2 = j;
        self
    }

    /// Adds a section change over its span (the mesh gets nodes at its edges).
    pub fn with_addition(mut self, addition: SectionAddition) -> Self {
        self.additions.push(addition);
        self
    }

    /// Requires a mesh node at `y_m`.
    pub fn with_node(mut self, y_m: f64) -> Self {
        self.required_nodes_m.push(y_m);
        self
    }

    /// The link of a profile with each patch pair as a sandwich over its
    /// overall span and nodes at the edges of its active span.
    pub fn from_link(link: &Link, patches: &[Patch]) -> Self {
        let h = link.thickness_m;
        let mut layout = Self::uniform(
            link.length_m,
            link.youngs_modulus_pa * link.width_m * h.powi(3) / 12.0,
            link.density_kg_m3 * link.width_m * h,
            link.tip_mass_kg,
        )
        .with_tip_inertia(link.tip_inertia_kg_m2);
        for patch in patches {
            let (a, b) = active_span(patch);
            layout = layout.with_addition(patch_pair_section(h, patch)).with_node(a).with_node(b);
        }
        layout
    }

    /// EI and ρA at `y_m`: the base section plus every addition whose span
    /// contains it (edges count as inside; the solver samples element midpoints).
    pub fn section_at(&self, y_m: f64) -> (f64, f64) {
        self.additions
            .iter()
            .filter(|a| a.start_m <= y_m && y_m <= a.end_m)
            .fold((self.bending_stiffness_n_m2, self.mass_per_length_kg_m), |(ei, ra), a| {
                (ei + a.bending_stiffness_n_m2, ra + a.mass_per_length_kg_m)
            })
    }

    fn validate(&self) -> Result<(), FeError> {
        let l = self.length_m;
        if !(l.is_finite() && l > 0.0) {
            return Err(FeError::Length(l));
        }
        if !(self.tip_mass_kg.is_finite() && self.tip_mass_kg >= 0.0) {
            return Err(FeError::TipMass(self.tip_mass_kg));
        }
        if !(self.tip_inertia_kg_m2.is_finite() && self.tip_inertia_kg_m2 >= 0.0) {
            return Err(FeError::TipInertia(self.tip_inertia_kg_m2));
        }
        for a in &self.additions {
            if !(0.0 <= a.start_m && a.start_m < a.end_m && a.end_m <= l) {
                return Err(FeError::Span {
                    what: "section addition",
                    start_m: a.start_m,
                    end_m: a.end_m,
                    length_m: l,
                });
            }
        }
        for &y in &self.required_nodes_m {
            if !(0.0..=l).contains(&y) {
                return Err(FeError::Span { what: "required node", start_m: y, end_m: y, length_m: l });
            }
        }
        Ok(())
    }

    /// Node positions: a node at every section edge and required node, and at
    /// least `elements` elements, each segment between those split evenly into
    /// pieces no longer than `L / elements`.
    pub fn mesh_nodes(&self, elements: usize) -> Result<Vec<f64>, FeError> {
        self.validate()?;
        if elements == 0 || elements > MAX_ELEMENTS {
            return Err(FeError::Elements(elements));
        }
        let l = self.length_m;
        let mut breaks = vec![0.0, l];
        breaks.extend(self.additions.iter().flat_map(|a| [a.start_m, a.end_m]));
        breaks.extend(self.required_nodes_m.iter().copied());
        breaks.sort_by(f64::total_cmp);
        // Points closer than this are one point: a sliver element would only
        // worsen the conditioning.
        let merge = 1e-9 * l;
        breaks.dedup_by(|b, a| (*b - *a).abs() <= merge);
        if let Some(last) = breaks.last_mut() {
            *last = l;
        }
        let target = l / elements as f64;
        let mut nodes = vec![0.0];
        for pair in breaks.windows(2) {
            let (p, q) = (pair[0], pair[1]);
            // Tolerance so that an exact multiple of the target does not round up.
            let pieces = (((q - p) / target) - 1e-9).ceil().max(1.0) as usize;
            for k in 1..=pieces {
                nodes.push(if k == pieces { q } else { p + (q - p) * k as f64 / pieces as f64 });
            }
        }
        // The splits at the required nodes add at most one element each to
        // the `elements` checked above.
        Ok(nodes)
    }
}

/// The electroded span of a patch, centred in its overall span.
pub fn active_span(patch: &Patch) -> (f64, f64) {
    let centre = 0.5 * (patch.start_m + patch.end_m);
    (centre - 0.5 * patch.active_length_m, centre + 0.5 * patch.active_length_m)
}

/// A pair of identical patches, one on each face of a link `link_thickness_m`
/// thick, as a three-layer sandwich about the link's mid-plane (docs/model.md §1;
/// replaces Eq 2's own-centroid term).
pub fn patch_pair_section(link_thickness_m: f64, patch: &Patch) -> SectionAddition {
    let half = 0.5 * link_thickness_m;
    let hp = patch.thickness_m;
    SectionAddition {
        start_m: patch.start_m,
        end_m: patch.end_m,
        bending_stiffness_n_m2: 2.0
            * patch.youngs_modulus_pa
            * patch.width_m
            * ((half + hp).powi(3) - half.powi(3))
            / 3.0,
        mass_per_length_kg_m: 2.0 * patch.density_kg_m3 * patch.width_m * hp,
    }
}

/// One element of the solved mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Element {
    pub start_m: f64,
    pub end_m: f64,
    pub bending_stiffness_n_m2: f64,
    pub mass_per_length_kg_m: f64,
}

impl Element {
    fn len(&self) -> f64 {
        self.end_m - self.start_m
    }

    /// Hermite cubic stiffness `∫ EI N''ᵢ N''ⱼ dy`, dof order `[w₀, θ₀, w₁, θ₁]`.
    fn stiffness(&self) -> [[f64; 4]; 4] {
        let l = self.len();
        let c = self.bending_stiffness_n_m2 / l.powi(3);
        let (l2, l1) = (l * l, l);
        [
            [12.0 * c, 6.0 * l1 * c, -12.0 * c, 6.0 * l1 * c],
            [6.0 * l1 * c, 4.0 * l2 * c, -6.0 * l1 * c, 2.0 * l2 * c],
            [-12.0 * c, -6.0 * l1 * c, 12.0 * c, -6.0 * l1 * c],
            [6.0 * l1 * c, 2.0 * l2 * c, -6.0 * l1 * c, 4.0 * l2 * c],
        ]
    }

    /// Consistent mass `∫ ρA Nᵢ Nⱼ dy`.
    fn mass(&self) -> [[f64; 4]; 4] {
        let l = self.len();
        let c = self.mass_per_length_kg_m * l / 420.0;
        let l2 = l * l;
        [
            [156.0 * c, 22.0 * l * c, 54.0 * c, -13.0 * l * c],
            [22.0 * l * c, 4.0 * l2 * c, 13.0 * l * c, -3.0 * l2 * c],
            [54.0 * c, 13.0 * l * c, 156.0 * c, -22.0 * l * c],
            [-13.0 * l * c, -3.0 * l2 * c, -22.0 * l * c, 4.0 * l2 * c],
        ]
    }

    /// `∫ ρA Nᵢ dy`: the exact first moment of the shape functions.
    fn load(&self) -> [f64; 4] {
        let l = self.len();
        let m = self.mass_per_length_kg_m;
        [m * l / 2.0, m * l * l / 12.0, m * l / 2.0, -m * l * l / 12.0]
    }

    /// Hermite shape functions and their y-derivatives at local `ξ ∈ [0, 1]`.
    fn shape_functions(&self, xi: f64) -> ([f64; 4], [f64; 4]) {
        let l = self.len();
        let (x2, x3) = (xi * xi, xi * xi * xi);
        let n = [1.0 - 3.0 * x2 + 2.0 * x3, l * (xi - 2.0 * x2 + x3), 3.0 * x2 - 2.0 * x3, l * (x3 - x2)];
        let dn = [
            (-6.0 * xi + 6.0 * x2) / l,
            1.0 - 4.0 * xi + 3.0 * x2,
            (6.0 * xi - 6.0 * x2) / l,
            3.0 * x2 - 2.0 * xi,
        ];
        (n, dn)
    }
}

/// The lowest modes of a beam, mass-normalised, with `φ(L) > 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct FeModes {
    nodes_m: Vec<f64>,
    elements: Vec<Element>,
    tip_mass_kg: f64,
    omega_sq: Vec<f64>,
    /// Per mode, the nodal dofs `[w₀, θ₀, w₁, θ₁, …]` including the clamped node.
    shapes: Vec<DVector<f64>>,
}

impl FeModes {
    /// Meshes `layout` with at least `elements` elements and solves its lowest
    /// `modes` modes.
    pub fn solve(layout: &BeamLayout, elements: usize, modes: usize) -> Result<Self, FeError> {
        let nodes_m = layout.mesh_nodes(elements)?;
        let elements: Vec<Element> = nodes_m
            .windows(2)
            .map(|p| {
                let (ei, ra) = layout.section_at(0.5 * (p[0] + p[1]));
                Element { start_m: p[0], end_m: p[1], bending_stiffness_n_m2: ei, mass_per_length_kg_m: ra }
            })
            .collect();
        for e in &elements {
            let (ei, ra) = (e.bending_stiffness_n_m2, e.mass_per_length_kg_m);
            if !(ei.is_finite() && ei > 0.0 && ra.is_finite() && ra > 0.0) {
                return Err(FeError::Section {
                    y_m: 0.5 * (e.start_m + e.end_m),
                    bending_stiffness_n_m2: ei,
                    mass_per_length_kg_m: ra,
                });
            }
        }
        // The clamp removes node 0's two dofs; free dof i is global dof i + 2.
        let free = 2 * elements.len();
        if modes == 0 {
            return Err(FeError::NoModes);
        }
        if modes > free {
            return Err(FeError::TooManyModes { requested: modes, available: free });
        }
        let (k, m) = assemble(&elements, layout.tip_mass_kg, layout.tip_inertia_kg_m2);
        let (omega_sq, free_shapes) = lowest_modes(k, &m, modes)?;
        let shapes = free_shapes
            .into_iter()
            .map(|v| {
                let mut full = DVector::zeros(free + 2);
                full.rows_mut(2, free).copy_from(&v);
                full
            })
            .collect();
        Ok(Self { nodes_m, elements, tip_mass_kg: layout.tip_mass_kg, omega_sq, shapes })
    }

    /// Number of modes solved.
    pub fn len(&self) -> usize {
        self.omega_sq.len()
    }

    pub fn is_empty(&self) -> bool {
        self.omega_sq.is_empty()
    }

    /// The mesh node positions, m.
    pub fn nodes_m(&self) -> &[f64] {
        &self.nodes_m
    }

    /// The elements with their sections (after any stiffness scale).
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }

    pub fn tip_mass_kg(&self) -> f64 {
        self.tip_mass_kg
    }

    pub fn length_m(&self) -> f64 {
        self.nodes_m[self.nodes_m.len() - 1]
    }

    fn check(&self, n: usize) -> Result<(), FeError> {
        if n < self.len() {
            Ok(())
        } else {
            Err(FeError::NoSuchMode { index: n, available: self.len() })
        }
    }

    /// ωₙ, rad/s, for the zero-based mode index `n`.
    pub fn omega(&self, n: usize) -> Result<f64, FeError> {
        self.check(n)?;
        Ok(self.omega_sq[n].sqrt())
    }

    pub fn frequency_hz(&self, n: usize) -> Result<f64, FeError> {
        Ok(self.omega(n)? / (2.0 * std::f64::consts::PI))
    }

    /// `(φₙ(y), φₙ'(y))` by Hermite interpolation, 1/√kg and 1/(m·√kg).
    pub fn shape_and_slope(&self, n: usize, y_m: f64) -> Result<(f64, f64), FeError> {
        self.check(n)?;
        let l = self.length_m();
        if !(0.0..=l).contains(&y_m) {
            return Err(FeError::OutsideBeam { y_m, length_m: l });
        }
        let e = self.nodes_m.partition_point(|&x| x <= y_m).clamp(1, self.elements.len()) - 1;
        let el = &self.elements[e];
        let (nf, dnf) = el.shape_functions((y_m - el.start_m) / el.len());
        let d = self.shapes[n].rows(2 * e, 4);
        let w = (0..4).map(|i| nf[i] * d[i]).sum();
        let dw = (0..4).map(|i| dnf[i] * d[i]).sum();
        Ok((w, dw))
    }

    pub fn shape(&self, n: usize, y_m: f64) -> Result<f64, FeError> {
        Ok(self.shape_and_slope(n, y_m)?.0)
    }

    pub fn slope(&self, n: usize, y_m: f64) -> Result<f64, FeError> {
        Ok(self.shape_and_slope(n, y_m)?.1)
    }

    /// φₙ(L), 1/√kg.
    pub fn tip_shape(&self, n: usize) -> Result<f64, FeError> {
        self.check(n)?;
        Ok(self.shapes[n][2 * self.elements.len()])
    }

    /// Γₙ = ∫ρAφₙ dy + Mt φₙ(L), √kg, exact for the Hermite interpolant.
    pub fn participation(&self, n: usize) -> Result<f64, FeError> {
        let tip = self.tip_shape(n)?;
        let d = &self.shapes[n];
        let body: f64 = self
            .elements
            .iter()
            .enumerate()
            .map(|(e, el)| el.load().iter().enumerate().map(|(i, f)| f * d[2 * e + i]).sum::<f64>())
            .sum();
        Ok(body + self.tip_mass_kg * tip)
    }

    /// The same beam with EI scaled by `scale` everywhere: shapes and masses
    /// are unchanged, every ωₙ² is multiplied by `scale`.
    pub fn with_stiffness_scale(mut self, scale: f64) -> Result<Self, FeError> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(FeError::StiffnessScale(scale));
        }
        self.omega_sq.iter_mut().for_each(|w2| *w2 *= scale);
        self.elements.iter_mut().for_each(|e| e.bending_stiffness_n_m2 *= scale);
        Ok(self)
    }
}

/// Global stiffness and mass on the free dofs (node 0 clamped).
fn assemble(elements: &[Element], tip_mass_kg: f64, tip_inertia_kg_m2: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let free = 2 * elements.len();
    let mut k = DMatrix::zeros(free, free);
    let mut m = DMatrix::zeros(free, free);
    for (e, el) in elements.iter().enumerate() {
        let (ke, me) = (el.stiffness(), el.mass());
        for i in 0..4 {
            for j in 0..4 {
                let (gi, gj) = (2 * e + i, 2 * e + j);
                if gi >= 2 && gj >= 2 {
                    k[(gi - 2, gj - 2)] += ke[i][j];
                    m[(gi - 2, gj - 2)] += me[i][j];
                }
            }
        }
    }
    m[(free - 2, free - 2)] += tip_mass_kg;
    m[(free - 1, free - 1)] += tip_inertia_kg_m2;
    (k, m)
}

/// Lowest `count` modes of `K φ = ω² M φ`, mass-normalised with `φ(L) > 0`.
///
/// Accuracy: the assembled K rounds its entries (≈ EI/l³) far above the
/// lowest ω² it encodes, which leaves a floor of about 1e-10 relative on ω₁
/// at 32 elements and 1e-8 at 128. Diagonal scaling of the dofs does not move
/// that floor; it is far below the discretisation error that matters (1e-4).
fn lowest_modes(
    k: DMatrix<f64>,
    m: &DMatrix<f64>,
    count: usize,
) -> Result<(Vec<f64>, Vec<DVector<f64>>), FeError> {
    let n = k.nrows();
    let chol = Cholesky::new(k).ok_or(FeError::NotPositiveDefinite("stiffness"))?;
    let l = chol.l();
    // A = L⁻¹ M L⁻ᵀ = L⁻¹ (L⁻¹ M)ᵀ since M is symmetric.
    let y = l.solve_lower_triangular(m).ok_or(FeError::NotPositiveDefinite("stiffness"))?;
    let a = l.solve_lower_triangular(&y.transpose()).ok_or(FeError::NotPositiveDefinite("stiffness"))?;
    let a = 0.5 * (&a + a.transpose());
    let eig = SymmetricEigen::try_new(a, f64::EPSILON, 1000 * n).ok_or(FeError::EigenNoConvergence)?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let mut omega_sq = Vec::with_capacity(count);
    let mut shapes = Vec::with_capacity(count);
    for &i in order.iter().take(count) {
        // μ = 1/ω²: the lowest modes are the largest μ.
        let mu = eig.eigenvalues[i];
        if !(mu.is_finite() && mu > 0.0) {
            return Err(FeError::NotPositiveDefinite("mass"));
        }
        let x = eig.eigenvectors.column(i).into_owned();
        let mut phi = l.tr_solve_lower_triangular(&x).ok_or(FeError::NotPositiveDefinite("stiffness"))?;
        let modal_mass = phi.dot(&(m * &phi));
        if !(modal_mass.is_finite() && modal_mass > 0.0) {
            return Err(FeError::NotPositiveDefinite("mass"));
        }
        phi /= modal_mass.sqrt();
        let tip = phi[n - 2];
        // A cantilever mode never has a node exactly at the free end, but fall
        // back on the largest translation so the sign is never left to chance.
        let reference = if tip.abs() > 1e-12 * phi.amax() {
            tip
        } else {
            (0..n)
                .step_by(2)
                .map(|j| phi[j])
                .fold(0.0, |acc: f64, v| if v.abs() > acc.abs() { v } else { acc })
        };
        if reference < 0.0 {
            phi = -phi;
        }
        omega_sq.push(1.0 / mu);
        shapes.push(phi);
    }
    Ok((omega_sq, shapes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_link() -> BeamLayout {
        BeamLayout::uniform(0.272, 70e9 * 0.0397 * 0.0004f64.powi(3) / 12.0, 2700.0 * 0.0397 * 0.0004, 0.012)
    }

    #[test]
    fn mesh_has_nodes_at_every_edge_and_enough_elements() {
        let layout = paper_link()
            .with_addition(SectionAddition {
                start_m: 0.025,
                end_m: 0.091,
                bending_stiffness_n_m2: 0.1,
                mass_per_length_kg_m: 0.1,
            })
            .with_node(0.03)
            .with_node(0.086);
        let nodes = layout.mesh_nodes(60).unwrap();
        let elements = nodes.len() - 1;
        assert!(elements >= 60, "{elements} elements");
        for y in [0.0, 0.025, 0.03, 0.086, 0.091, 0.272] {
            assert!(nodes.iter().any(|&x| (x - y).abs() < 1e-15), "no node at {y}");
        }
        let max = nodes.windows(2).map(|p| p[1] - p[0]).fold(0.0, f64::max);
        assert!(max <= 0.272 / 60.0 * (1.0 + 1e-9), "largest element {max}");
        assert!(nodes.windows(2).all(|p| p[1] > p[0]));
    }

    #[test]
    fn sandwich_section_by_hand() {
        // Actuator pair of bench_shaker: h = 0.4 mm, hp = 0.3 mm, Wp = 31 mm, Ep = 60.48 GPa.
        // (0.0002 + 0.0003)³ − 0.0002³ = 1.25e-10 − 8e-12 = 1.17e-10 m³
        // ΔEI = 2·60.48e9·0.031·1.17e-10/3 = 3.74976e9·1.17e-10/3 = 0.14624064 N·m²
        // ΔρA = 2·5440·0.031·0.0003 = 0.101184 kg/m
        let patch = Patch {
            role: crate::profile::PatchRole::Actuator,
            start_m: 0.025,
            end_m: 0.091,
            width_m: 0.031,
            thickness_m: 0.0003,
            active_length_m: 0.056,
            active_width_m: 0.028,
            density_kg_m3: 5440.0,
            youngs_modulus_pa: 60.48e9,
            e31_c_m2: -11.6,
            capacitance_f: 113.06e-9,
        };
        let s = patch_pair_section(0.0004, &patch);
        assert!((s.bending_stiffness_n_m2 - 0.14624064).abs() < 1e-12);
        assert!((s.mass_per_length_kg_m - 0.101184).abs() < 1e-12);
        let (a, b) = active_span(&patch);
        assert!((a - 0.030).abs() < 1e-15 && (b - 0.086).abs() < 1e-15);
    }

    #[test]
    fn shape_interpolation_matches_nodes_and_is_c1() {
        let modes = FeModes::solve(&paper_link(), 10, 3).unwrap();
        let y = modes.nodes_m()[4];
        for n in 0..3 {
            let (w_left, d_left) = modes.shape_and_slope(n, y - 1e-12).unwrap();
            let (w, d) = modes.shape_and_slope(n, y).unwrap();
            assert!((w - w_left).abs() < 1e-9 && (d - d_left).abs() < 1e-7);
            assert_eq!(modes.shape(n, 0.0).unwrap(), 0.0);
            assert_eq!(modes.slope(n, 0.0).unwrap(), 0.0);
            assert!(modes.tip_shape(n).unwrap() > 0.0);
            assert_eq!(modes.shape(n, 0.272).unwrap(), modes.tip_shape(n).unwrap());
        }
        assert!(matches!(modes.shape(3, 0.1), Err(FeError::NoSuchMode { .. })));
        assert!(matches!(modes.shape(0, 0.3), Err(FeError::OutsideBeam { .. })));
    }

    #[test]
    fn stiffness_scale_equals_resolving_with_scaled_ei() {
        let base = paper_link();
        let mut stiff = base.clone();
        stiff.bending_stiffness_n_m2 *= 1.3;
        let scaled = FeModes::solve(&base, 20, 3).unwrap().with_stiffness_scale(1.3).unwrap();
        let resolved = FeModes::solve(&stiff, 20, 3).unwrap();
        for n in 0..3 {
            let (a, b) = (scaled.omega(n).unwrap(), resolved.omega(n).unwrap());
            assert!((a / b - 1.0).abs() < 1e-10, "mode {n}: {a} vs {b}");
            let (pa, pb) = (scaled.tip_shape(n).unwrap(), resolved.tip_shape(n).unwrap());
            assert!((pa / pb - 1.0).abs() < 1e-8);
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(matches!(FeModes::solve(&paper_link(), 0, 1), Err(FeError::Elements(0))));
        assert!(matches!(FeModes::solve(&paper_link(), 2, 5), Err(FeError::TooManyModes { .. })));
        let mut neg = paper_link();
        neg.mass_per_length_kg_m = -1.0;
        assert!(matches!(FeModes::solve(&neg, 4, 1), Err(FeError::Section { .. })));
        let outside = paper_link().with_node(0.3);
        assert!(matches!(FeModes::solve(&outside, 4, 1), Err(FeError::Span { .. })));
    }
}
