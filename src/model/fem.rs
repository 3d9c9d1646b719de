//! The discretisation: Lagrange finite elements for θ(s) with nodes on every segment boundary,
//! and the discrete total energy with its gradient and (banded) Hessian.
//!
//! All effects are conservative, so equilibrium is stationarity of
//! `Π(θ) = ∫ ½ EI (θ' − K)² − V(s)·t(θ) ds − M_tip θ(L)`, where `V(s)` collects every dead,
//! shape-independent vector field that acts on the tangent `t = (cos θ, sin θ)`: the force carried
//! through the section (tip force plus the weight outboard of s) and the magnetic couple
//! (`q_m = t × Q`, model.md). Its second variation is the discrete tangent stiffness used for
//! stability. θ is never wrapped.

// Index loops mirror the matrix formulas; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

use crate::model::banded::{CubicRows, Ldlt, SymmetricBanded};
use crate::model::trig;

/// Element layout over the beam. Zero-length segments get no element.
#[derive(Debug, Clone)]
pub struct Mesh {
    pub degree: usize,
    pub elements: Vec<Element>,
    pub length: f64,
    pub clamp_angle: f64,
    basis: ReferenceBasis,
}

#[derive(Debug, Clone, Copy)]
pub struct Element {
    pub segment: usize,
    pub start: f64,
    pub length: f64,
}

/// Basis values at the Gauss points of the reference element [0, 1].
#[derive(Debug, Clone)]
struct ReferenceBasis {
    weights: Vec<f64>,
    /// values[q * (p + 1) + k] = N_k(ξ_q)
    values: Vec<f64>,
    /// slopes[q * (p + 1) + k] = dN_k/dξ (ξ_q)
    slopes: Vec<f64>,
    points: Vec<f64>,
    /// 1 / Π_{m≠k} (x_k − x_m) of the equispaced nodes: N_k(ξ) = this · Π_{m≠k} (ξ − x_m).
    inverse_denominators: Vec<f64>,
    /// The 5-point Gauss rule on [0, 1] of `chord`, computed once (not per chord).
    chord_points: [f64; 5],
    chord_weights: [f64; 5],
}

/// A 5-point Gauss chord and what it is summed from ([`Mesh::gauss_chord`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct GaussChord<const NP: usize> {
    pub chord: [f64; 2],
    /// The rule's weights on [0, 1].
    pub weights: [f64; 5],
    /// values[q][k] = N_k at the q-th point.
    pub values: [[f64; NP]; 5],
    /// sin θ and cos θ at the five points, then at b.
    pub sines: [f64; 6],
    pub cosines: [f64; 6],
}

/// Loads at one point of the path, laid out for assembly.
#[derive(Debug, Clone, Default)]
pub struct LoadState {
    /// Eigen-curvature K per element.
    pub eigen_curvature: Vec<f64>,
    /// The field V at every quadrature point (element-major); empty when no effect depends on
    /// the shape.
    pub field: Vec<[f64; 2]>,
    pub tip_moment: f64,
}

/// Energy, gradient and Hessian of the discrete problem with respect to the free nodal angles
/// (every node but the clamped one).
pub struct Assembly {
    pub energy: f64,
    pub gradient: Vec<f64>,
    pub hessian: SymmetricBanded,
}

/// One call of the assembly kernel: its inputs, its output and, for Newton's cubic elements, the
/// factorisation that takes each Hessian row as soon as it is final.
struct AssemblyJob<'a, 'r, 'f> {
    theta: &'a [f64],
    stiffness: &'a [f64],
    loads: &'a LoadState,
    with_energy: bool,
    out: &'a mut Assembly,
    rows: Option<&'r mut CubicRows<'f>>,
}

/// Gauss–Legendre points and weights on [0, 1].
pub fn gauss_legendre(count: usize) -> (Vec<f64>, Vec<f64>) {
    let (x, w): (&[f64], &[f64]) = match count {
        1 => (&[0.0], &[2.0]),
        2 => (&[-0.577_350_269_189_625_8, 0.577_350_269_189_625_8], &[1.0, 1.0]),
        3 => (
            &[-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4],
            &[0.555_555_555_555_555_6, 0.888_888_888_888_889, 0.555_555_555_555_555_6],
        ),
        4 => (
            &[
                -0.861_136_311_594_052_6,
                -0.339_981_043_584_856_3,
                0.339_981_043_584_856_3,
                0.861_136_311_594_052_6,
            ],
            &[
                0.347_854_845_137_453_9,
                0.652_145_154_862_546_1,
                0.652_145_154_862_546_1,
                0.347_854_845_137_453_9,
            ],
        ),
        _ => (
            &[
                -0.906_179_845_938_664,
                -0.538_469_310_105_683,
                0.0,
                0.538_469_310_105_683,
                0.906_179_845_938_664,
            ],
            &[
                0.236_926_885_056_189_1,
                0.478_628_670_499_366_5,
                0.568_888_888_888_888_9,
                0.478_628_670_499_366_5,
                0.236_926_885_056_189_1,
            ],
        ),
    };
    (x.iter().map(|v| 0.5 * (v + 1.0)).collect(), w.iter().map(|v| 0.5 * v).collect())
}

/// Lagrange basis of degree `p` on equispaced nodes of [0, 1], and its derivative, at `xi`.
pub fn lagrange(p: usize, xi: f64, values: &mut [f64], slopes: &mut [f64]) {
    let node = |k: usize| k as f64 / p as f64;
    for k in 0..=p {
        let mut v = 1.0;
        let mut d = 0.0;
        for m in (0..=p).filter(|&m| m != k) {
            let denom = node(k) - node(m);
            // Product rule accumulated incrementally.
            d = d * (xi - node(m)) / denom + v / denom;
            v *= (xi - node(m)) / denom;
        }
        values[k] = v;
        slopes[k] = d;
    }
}

impl ReferenceBasis {
    fn new(p: usize, points: usize) -> Self {
        let (xs, weights) = gauss_legendre(points);
        let mut values = vec![0.0; points * (p + 1)];
        let mut slopes = vec![0.0; points * (p + 1)];
        for (q, &xi) in xs.iter().enumerate() {
            let r = q * (p + 1)..(q + 1) * (p + 1);
            let (v, s) = (&mut values[r.clone()], &mut slopes[r]);
            lagrange(p, xi, v, s);
        }
        let node = |k: usize| k as f64 / p as f64;
        let inverse_denominators = (0..=p)
            .map(|k| 1.0 / (0..=p).filter(|&m| m != k).map(|m| node(k) - node(m)).product::<f64>())
            .collect();
        let (chord_points, chord_weights) = gauss_legendre(5);
        Self {
            weights,
            values,
            slopes,
            points: xs,
            inverse_denominators,
            chord_points: chord_points.try_into().expect("5 points"),
            chord_weights: chord_weights.try_into().expect("5 weights"),
        }
    }
}

impl Mesh {
    /// Distributes about `elements` elements over the non-empty segments in proportion to their
    /// length times `density` (one weight per segment), at least one per segment, so that nodes
    /// fall on every segment boundary.
    pub fn new(
        degree: usize,
        elements: usize,
        segment_lengths: &[f64],
        density: &[f64],
        clamp_angle: f64,
    ) -> Self {
        let length: f64 = segment_lengths.iter().sum();
        let weighted: f64 = segment_lengths.iter().zip(density).map(|(l, d)| l * d).sum();
        let mut list = Vec::new();
        let mut start = 0.0;
        for (segment, (&l, &d)) in segment_lengths.iter().zip(density).enumerate() {
            if l <= 0.0 {
                continue;
            }
            let count = ((elements as f64 * l * d / weighted).round() as usize).max(1);
            let h = l / count as f64;
            for k in 0..count {
                list.push(Element { segment, start: start + k as f64 * h, length: h });
            }
            start += l;
        }
        Self {
            degree,
            elements: list,
            length,
            clamp_angle,
            basis: ReferenceBasis::new(degree, degree + 1),
        }
    }

    /// The same mesh with every element in `split` (indices, any order) cut in two halves.
    pub fn split(&self, split: &[usize]) -> Self {
        let mut marked = vec![false; self.elements.len()];
        split.iter().for_each(|&e| marked[e] = true);
        let mut elements = Vec::with_capacity(self.elements.len() + split.len());
        for (el, &cut) in self.elements.iter().zip(&marked) {
            if cut {
                let half = 0.5 * el.length;
                elements.push(Element { length: half, ..*el });
                elements.push(Element { start: el.start + half, length: half, ..*el });
            } else {
                elements.push(*el);
            }
        }
        Self { elements, ..self.clone() }
    }

    /// Bending moment EI (θ' − K) at the two ends of every element. The exact moment is
    /// continuous, so its jumps between neighbours measure the local discretisation error.
    pub fn end_moments(&self, theta: &[f64], stiffness: &[f64], eigen: &[f64]) -> Vec<[f64; 2]> {
        let p = self.degree;
        let mut values = vec![0.0; p + 1];
        let mut slopes = vec![0.0; p + 1];
        let mut ends = [vec![0.0; p + 1], vec![0.0; p + 1]];
        for (xi, end) in [0.0, 1.0].into_iter().zip(ends.iter_mut()) {
            lagrange(p, xi, &mut values, &mut slopes);
            end.copy_from_slice(&slopes);
        }
        self.elements
            .iter()
            .enumerate()
            .map(|(e, el)| {
                let curvature =
                    |w: &[f64]| (0..=p).map(|k| w[k] * theta[e * p + k]).sum::<f64>() / el.length;
                [
                    stiffness[e] * (curvature(&ends[0]) - eigen[e]),
                    stiffness[e] * (curvature(&ends[1]) - eigen[e]),
                ]
            })
            .collect()
    }

    pub fn node_count(&self) -> usize {
        self.elements.len() * self.degree + 1
    }

    pub fn points_per_element(&self) -> usize {
        self.basis.weights.len()
    }

    /// The assembly's rule on the reference element [0, 1] (degree + 1 Gauss points): points,
    /// weights, and the basis values and slopes, `[q * (degree + 1) + k]` = N_k(ξ_q), N_k'(ξ_q).
    pub(crate) fn reference_rule(&self) -> (&[f64], &[f64], &[f64], &[f64]) {
        let b = &self.basis;
        (&b.points, &b.weights, &b.values, &b.slopes)
    }

    /// Arc length of every quadrature point, element-major.
    pub fn quadrature_points(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.elements.len() * self.points_per_element());
        for e in &self.elements {
            out.extend(self.basis.points.iter().map(|xi| e.start + xi * e.length));
        }
        out
    }

    /// Arc length of every node.
    pub fn node_positions(&self) -> Vec<f64> {
        let p = self.degree;
        let mut out = Vec::with_capacity(self.node_count());
        for e in &self.elements {
            out.extend((0..p).map(|k| e.start + e.length * k as f64 / p as f64));
        }
        out.push(self.length);
        out
    }

    /// Π, ∇Π and ∇²Π over the free nodes at nodal angles `theta` (all nodes, clamp first).
    /// `stiffness` is EI per element. The energy is only summed when `with_energy`.
    pub fn assemble(
        &self,
        theta: &[f64],
        stiffness: &[f64],
        loads: &LoadState,
        with_energy: bool,
        out: &mut Assembly,
    ) {
        self.assemble_job(AssemblyJob { theta, stiffness, loads, with_energy, out, rows: None });
    }

    /// [`assemble`](Self::assemble) (without the energy) and the LDLᵀ factorisation of the
    /// Hessian into `factor`, as Newton needs them: for cubic elements each row is factored as
    /// soon as the elements that add to it are done, so the factorisation's chain of divisions
    /// overlaps the assembly. The same bits as assembling, then factoring. False when the
    /// factorisation does not exist (a zero or non-finite pivot).
    pub fn assemble_factored(
        &self,
        theta: &[f64],
        stiffness: &[f64],
        loads: &LoadState,
        out: &mut Assembly,
        factor: &mut Ldlt,
    ) -> bool {
        if (self.degree, self.points_per_element()) != (3, 4) {
            self.assemble(theta, stiffness, loads, false, out);
            return out.hessian.factor_shifted_into(0.0, factor);
        }
        let mut rows = CubicRows::new(factor, out.hessian.size(), 0.0);
        let with_energy = false;
        self.assemble_job(AssemblyJob {
            theta,
            stiffness,
            loads,
            with_energy,
            out,
            rows: Some(&mut rows),
        });
        rows.finish()
    }

    fn assemble_job(&self, job: AssemblyJob) {
        // The kernel is compiled per degree: fixed-size loops unroll and lose their bounds
        // checks (assembly is about half of an evaluation).
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = trig::Avx2::detect() {
            // SAFETY: the CPU has AVX2 (detected just above).
            unsafe { self.assemble_avx2(avx2, job) };
            return;
        }
        self.assemble_by_degree(trig::Baseline, job);
    }

    /// [`assemble`](Self::assemble) compiled for AVX2: the Gauss points of an element run four
    /// to a register. The same IEEE operations in the same order (no fused multiply-add), so the
    /// same bits as the baseline build.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn assemble_avx2(&self, avx2: trig::Avx2, job: AssemblyJob) {
        self.assemble_by_degree(avx2, job);
    }

    #[inline(always)]
    fn assemble_by_degree(&self, lanes: impl trig::Lanes, job: AssemblyJob) {
        match (self.degree, self.points_per_element()) {
            (1, 2) => self.assemble_fixed::<2, 2>(lanes, job),
            (2, 3) => self.assemble_fixed::<3, 3>(lanes, job),
            (3, 4) => self.assemble_fixed::<4, 4>(lanes, job),
            _ => unreachable!("degree 1–3 with degree + 1 Gauss points"),
        }
    }

    /// [`assemble`](Self::assemble) for `NP` = degree + 1 nodes and `NQ` Gauss points per
    /// element.
    #[inline(always)]
    fn assemble_fixed<const NP: usize, const NQ: usize>(
        &self,
        lanes: impl trig::Lanes,
        job: AssemblyJob,
    ) {
        let AssemblyJob { theta, stiffness, loads, with_energy, out, mut rows } = job;
        let p = NP - 1;
        let basis = &self.basis;
        let mut values = [[0.0; NP]; NQ];
        let mut slopes = [[0.0; NP]; NQ];
        for q in 0..NQ {
            values[q].copy_from_slice(&basis.values[q * NP..(q + 1) * NP]);
            slopes[q].copy_from_slice(&basis.slopes[q * NP..(q + 1) * NP]);
        }
        let weights: [f64; NQ] = basis.weights[..NQ].try_into().expect("NQ weights");
        // The bending part is quadratic in θ with a matrix fixed per element, EI/h · B with
        // B = ∫ N_k' N_l' dξ on the reference element; its gradient is EI/h · B θ − EI K · ∫ N_k'.
        // Only the field part needs the angle at every Gauss point.
        let mut bending = [[0.0; NP]; NP];
        let mut slope_integrals = [0.0; NP];
        let mut products = [[[0.0; NP]; NP]; NQ];
        for q in 0..NQ {
            for k in 0..NP {
                slope_integrals[k] += weights[q] * slopes[q][k];
                for l in 0..NP {
                    bending[k][l] += weights[q] * slopes[q][k] * slopes[q][l];
                    products[q][k][l] = values[q][k] * values[q][l];
                }
            }
        }
        let elements = self.elements.len();
        assert!(
            stiffness.len() >= elements
                && loads.eigen_curvature.len() >= elements
                && theta.len() == elements * p + 1
                && out.gradient.len() == elements * p
                && out.hessian.size() == elements * p
                && out.hessian.half_bandwidth() == p
        );
        let has_field = !loads.field.is_empty();
        if has_field {
            assert!(loads.field.len() >= elements * NQ);
        }
        out.gradient.iter_mut().for_each(|g| *g = 0.0);
        out.hessian.clear();
        let width = p + 1;
        let band = out.hessian.band_mut();
        let mut energy = 0.0;
        for (e, el) in self.elements.iter().enumerate() {
            let h = el.length;
            let ei = stiffness[e];
            let k_e = loads.eigen_curvature[e];
            let first = e * p;
            let th: [f64; NP] = theta[first..first + NP].try_into().expect("NP angles");
            let mut local_g = [0.0; NP];
            let mut local_h = [[0.0; NP]; NP];
            if has_field {
                let field: &[[f64; 2]; NQ] =
                    loads.field[e * NQ..(e + 1) * NQ].try_into().expect("NQ field values");
                let mut angles = [0.0; NQ];
                for q in 0..NQ {
                    for k in 0..NP {
                        angles[q] += values[q][k] * th[k];
                    }
                }
                let (sines, cosines) = lanes.sin_cos(angles);
                for q in 0..NQ {
                    let (sin, cos) = (sines[q], cosines[q]);
                    let v = field[q];
                    let w = weights[q] * h;
                    // V·t and V·n (n = ∂t/∂θ), weighted.
                    let vt = w * (v[0] * cos + v[1] * sin);
                    let vn = w * (-v[0] * sin + v[1] * cos);
                    if with_energy {
                        energy -= vt;
                    }
                    for k in 0..NP {
                        local_g[k] -= vn * values[q][k];
                        for l in 0..=k {
                            local_h[k][l] += vt * products[q][k][l];
                        }
                    }
                }
            }
            let c = ei / h;
            // B's rows sum to zero, so B θ = B (θ − θ₀): relative to the element's first angle
            // the products do not cancel (θ is unwrapped and can be many radians).
            let mut relative = [0.0; NP];
            for m in 1..NP {
                relative[m] = th[m] - th[0];
            }
            for k in 0..NP {
                let mut bent = 0.0;
                for m in 1..NP {
                    bent += bending[k][m] * relative[m];
                }
                local_g[k] += c * bent - ei * k_e * slope_integrals[k];
                for l in 0..=k {
                    local_h[k][l] += c * bending[k][l];
                }
            }
            if with_energy {
                for q in 0..NQ {
                    let mut slope = 0.0;
                    for k in 1..NP {
                        slope += slopes[q][k] * relative[k];
                    }
                    let strain = slope / h - k_e;
                    energy += weights[q] * h * 0.5 * ei * strain * strain;
                }
            }
            // Free unknown i is node i + 1; the clamp (node 0) only enters the first element.
            let skip = usize::from(e == 0);
            for k in skip..NP {
                let row = first + k - 1;
                out.gradient[row] += local_g[k];
                // band[row][k − l] for l = k, k − 1, ..., skip: one bounds check per row.
                let entries = &mut band[row * width..row * width + (k - skip + 1)];
                for (offset, entry) in entries.iter_mut().enumerate() {
                    *entry += local_h[k][k - offset];
                }
            }
            if let Some(rows) = rows.as_deref_mut() {
                // The element's last node is shared with the next element.
                let final_rows = if e + 1 == elements { elements * p } else { first + p - 1 };
                rows.advance(band, final_rows);
            }
        }
        let last = out.gradient.len() - 1;
        out.gradient[last] -= loads.tip_moment;
        if with_energy {
            energy -= loads.tip_moment * theta[theta.len() - 1];
        }
        out.energy = energy;
    }

    pub fn new_assembly(&self) -> Assembly {
        let n = self.node_count() - 1;
        Assembly {
            energy: 0.0,
            gradient: vec![0.0; n],
            hessian: SymmetricBanded::zeros(n, self.degree),
        }
    }

    /// Angle at arc length `s` interpolated in element `e`.
    #[inline]
    pub(crate) fn angle_in(&self, theta: &[f64], e: usize, s: f64) -> f64 {
        let xi = self.xi_in(e, s);
        // Lagrange form with the constant denominators precomputed: no divisions on this path
        // (it runs five times for every output point of every evaluation).
        match self.degree {
            1 => self.angle_fixed::<2>(theta, e, xi),
            2 => self.angle_fixed::<3>(theta, e, xi),
            _ => self.angle_fixed::<4>(theta, e, xi),
        }
    }

    /// The Lagrange interpolant of element `e` at ξ for `NP` = degree + 1 nodes.
    #[inline(always)]
    fn angle_fixed<const NP: usize>(&self, theta: &[f64], e: usize, xi: f64) -> f64 {
        let p = NP - 1;
        let mut differences = [0.0; NP];
        for (m, d) in differences.iter_mut().enumerate() {
            *d = xi - m as f64 / p as f64;
        }
        let th = &theta[e * p..e * p + NP];
        let inverse = &self.basis.inverse_denominators[..NP];
        // `dot(basis_at(ξ), θ)` (the same bits), written out: an array of the basis costs the
        // solver's hot path about 9 k instructions per case-study document.
        let mut sum = 0.0;
        for k in 0..NP {
            let mut product = 1.0;
            for (m, d) in differences.iter().enumerate() {
                if m != k {
                    product *= d;
                }
            }
            sum += inverse[k] * product * th[k];
        }
        sum
    }

    /// The Lagrange basis N_k(ξ) for `NP` = degree + 1 nodes, with the constant denominators
    /// precomputed: products from 1.0 in m order, then times the inverse denominator (the
    /// angles and the sensitivities' moments both come from it).
    #[inline(always)]
    fn basis_at<const NP: usize>(&self, xi: f64) -> [f64; NP] {
        let p = NP - 1;
        let mut differences = [0.0; NP];
        for (m, d) in differences.iter_mut().enumerate() {
            *d = xi - m as f64 / p as f64;
        }
        let inverse = &self.basis.inverse_denominators[..NP];
        let mut out = [0.0; NP];
        for k in 0..NP {
            let mut product = 1.0;
            for (m, d) in differences.iter().enumerate() {
                if m != k {
                    product *= d;
                }
            }
            out[k] = inverse[k] * product;
        }
        out
    }

    /// ξ of arc length `s` in element `e`, clamped into [0, 1].
    #[inline(always)]
    pub(crate) fn xi_in(&self, e: usize, s: f64) -> f64 {
        let el = self.elements[e];
        ((s - el.start) / el.length).clamp(0.0, 1.0)
    }

    /// ∫ (cos θ, sin θ) ds over [a, b] inside element `e`: exact for linear elements (θ linear:
    /// a circular arc), 5-point Gauss otherwise.
    #[inline(always)]
    fn chord(&self, lanes: impl trig::Lanes, theta: &[f64], e: usize, a: f64, b: f64) -> [f64; 2] {
        if b <= a {
            return [0.0, 0.0];
        }
        if self.degree == 1 {
            let ta = self.angle_in(theta, e, a);
            let tb = self.angle_in(theta, e, b);
            return arc_chord(ta, tb, b - a);
        }
        let angles = match self.degree {
            2 => self.chord_angles::<3>(theta, e, a, b),
            _ => self.chord_angles::<4>(theta, e, a, b),
        };
        let (sines, cosines) = lanes.sin_cos(angles);
        self.gauss_sum(&sines, &cosines, b - a)
    }

    /// The angles at the chord rule's five points on [a, b] in element `e`, for `NP` = degree + 1
    /// nodes: `angle_in` at each point, its arithmetic unchanged, with the degree dispatched once
    /// per chord rather than per point (so the five points compile as one straight run).
    #[inline(always)]
    fn chord_angles<const NP: usize>(&self, theta: &[f64], e: usize, a: f64, b: f64) -> [f64; 5] {
        let xs = &self.basis.chord_points;
        let mut angles = [0.0; 5];
        for q in 0..5 {
            let xi = self.xi_in(e, a + xs[q] * (b - a));
            angles[q] = self.angle_fixed::<NP>(theta, e, xi);
        }
        angles
    }

    /// The Gauss chord of [a, b] in element `e` for `NP` = degree + 1 ≥ 3 nodes, with the basis
    /// values, sines and cosines it is summed from, and a sixth lane at `b` for the tangent there:
    /// for callers that differentiate the chord too (the sensitivities). Its chord has the bits of
    /// [`chord`](Self::chord)'s.
    #[inline(always)]
    pub(crate) fn gauss_chord<const NP: usize>(
        &self,
        lanes: impl trig::Lanes,
        theta: &[f64],
        e: usize,
        a: f64,
        b: f64,
    ) -> GaussChord<NP> {
        let p = NP - 1;
        let nodal = &theta[e * p..e * p + NP];
        let xs = &self.basis.chord_points;
        let mut values = [[0.0; NP]; 5];
        let mut angles = [0.0; 6];
        for q in 0..5 {
            values[q] = self.basis_at::<NP>(self.xi_in(e, a + xs[q] * (b - a)));
            angles[q] = dot(&values[q], nodal);
        }
        angles[5] = dot(&self.basis_at::<NP>(self.xi_in(e, b)), nodal);
        // Lanes are computed independently: the first five are those `chord` sums.
        let (sines, cosines) = lanes.sin_cos(angles);
        let chord = if b <= a {
            [0.0, 0.0]
        } else {
            let first = |v: [f64; 6]| -> [f64; 5] { [v[0], v[1], v[2], v[3], v[4]] };
            self.gauss_sum(&first(sines), &first(cosines), b - a)
        };
        GaussChord { chord, weights: self.basis.chord_weights, values, sines, cosines }
    }

    /// [`chord`](Self::chord)'s Gauss sum of the cosines and sines at its five points.
    #[inline(always)]
    fn gauss_sum(&self, sines: &[f64; 5], cosines: &[f64; 5], length: f64) -> [f64; 2] {
        let mut sum = [0.0, 0.0];
        for ((w, sin), cos) in self.basis.chord_weights.iter().zip(sines).zip(cosines) {
            sum[0] += w * cos;
            sum[1] += w * sin;
        }
        [sum[0] * length, sum[1] * length]
    }

    /// Positions r(s) at ascending arc lengths `s` (clamped into [0, L]).
    pub fn positions_at(&self, theta: &[f64], s: &[f64]) -> Vec<[f64; 2]> {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = trig::Avx2::detect() {
            // SAFETY: the CPU has AVX2 (detected just above).
            return unsafe { self.positions_at_avx2(avx2, theta, s) };
        }
        self.positions_at_portable(trig::Baseline, theta, s)
    }

    /// [`positions_at`](Self::positions_at) compiled for AVX2, as
    /// [`assemble_avx2`](Self::assemble_avx2): the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn positions_at_avx2(&self, avx2: trig::Avx2, theta: &[f64], s: &[f64]) -> Vec<[f64; 2]> {
        self.positions_at_portable(avx2, theta, s)
    }

    #[inline(always)]
    fn positions_at_portable(
        &self,
        lanes: impl trig::Lanes,
        theta: &[f64],
        s: &[f64],
    ) -> Vec<[f64; 2]> {
        let mut out = Vec::with_capacity(s.len());
        let mut e = 0;
        let mut origin = [0.0, 0.0];
        for &target in s {
            let target = target.clamp(0.0, self.length);
            while e + 1 < self.elements.len()
                && self.elements[e].start + self.elements[e].length <= target
            {
                let el = self.elements[e];
                let c = self.chord(lanes, theta, e, el.start, el.start + el.length);
                origin = [origin[0] + c[0], origin[1] + c[1]];
                e += 1;
            }
            let el = self.elements[e];
            let c = self.chord(lanes, theta, e, el.start, target.min(el.start + el.length));
            out.push([origin[0] + c[0], origin[1] + c[1]]);
        }
        out
    }

    /// Moves `element` forward to the element holding arc length `s` (clamped into [0, L]) and
    /// returns the clamped `s`: lookups at ascending arc lengths cost O(elements) in all.
    fn advance_to(&self, element: &mut usize, s: f64) -> f64 {
        let s = s.clamp(0.0, self.length);
        while *element + 1 < self.elements.len()
            && self.elements[*element].start + self.elements[*element].length < s
        {
            *element += 1;
        }
        s
    }

    /// Angles θ(s) at ascending arc lengths `s`.
    pub fn angles_at(&self, theta: &[f64], s: &[f64]) -> Vec<f64> {
        let mut e = 0;
        s.iter()
            .map(|&target| {
                let target = self.advance_to(&mut e, target);
                self.angle_in(theta, e, target)
            })
            .collect()
    }
}

impl Mesh {
    /// Curvatures θ'(s) of the discrete solution at ascending arc lengths `s` (one-sided at
    /// element ends: the discrete curvature jumps there).
    pub fn curvatures_at(&self, theta: &[f64], s: &[f64]) -> Vec<f64> {
        let p = self.degree;
        let mut values = vec![0.0; p + 1];
        let mut slopes = vec![0.0; p + 1];
        let mut e = 0;
        s.iter()
            .map(|&target| {
                let target = self.advance_to(&mut e, target);
                lagrange(p, self.xi_in(e, target), &mut values, &mut slopes);
                (0..=p).map(|k| slopes[k] * theta[e * p + k]).sum::<f64>() / self.elements[e].length
            })
            .collect()
    }
}

/// Σ_k a_k b_k, summed from 0.0 in k order.
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut sum = 0.0;
    for (x, y) in a.iter().zip(b) {
        sum += x * y;
    }
    sum
}

/// Chord of a circular arc of length `l` whose tangent turns linearly from `ta` to `tb`.
pub fn arc_chord(ta: f64, tb: f64, l: f64) -> [f64; 2] {
    let mid = 0.5 * (ta + tb);
    let half = 0.5 * (tb - ta);
    let sinc = if half.abs() < 1e-4 { 1.0 - half * half / 6.0 } else { half.sin() / half };
    let (sin, cos) = trig::sin_cos(mid);
    [l * sinc * cos, l * sinc * sin]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lagrange_is_a_partition_of_unity_with_zero_slope_sum() {
        for p in 1..=3 {
            let mut v = vec![0.0; p + 1];
            let mut d = vec![0.0; p + 1];
            for xi in [0.0, 0.13, 0.5, 0.77, 1.0] {
                lagrange(p, xi, &mut v, &mut d);
                assert!((v.iter().sum::<f64>() - 1.0).abs() < 1e-14);
                assert!(d.iter().sum::<f64>().abs() < 1e-12);
                // Reproduces x exactly: Σ N_k x_k = ξ, Σ N_k' x_k = 1.
                let x: f64 = (0..=p).map(|k| v[k] * k as f64 / p as f64).sum();
                let dx: f64 = (0..=p).map(|k| d[k] * k as f64 / p as f64).sum();
                assert!((x - xi).abs() < 1e-14 && (dx - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn gauss_rules_integrate_polynomials_exactly() {
        for n in 1..=5 {
            let (x, w) = gauss_legendre(n);
            for deg in 0..2 * n {
                let integral: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
                assert!((integral - 1.0 / (deg as f64 + 1.0)).abs() < 1e-14, "n {n} deg {deg}");
            }
        }
    }

    #[test]
    fn mesh_puts_nodes_on_segment_boundaries_and_skips_empty_segments() {
        let mesh = Mesh::new(2, 10, &[0.3, 0.0, 0.7], &[1.0; 3], 0.0);
        assert!(mesh.elements.iter().all(|e| e.segment != 1));
        let nodes = mesh.node_positions();
        assert!(nodes.iter().any(|&s| (s - 0.3).abs() < 1e-15));
        assert_eq!(nodes.len(), mesh.node_count());
        assert!((nodes.last().unwrap() - 1.0).abs() < 1e-15);
    }

    /// The AVX2 build of the assembly and of the positions must give the baseline's bits: the
    /// fronts an optimisation produces must not depend on the CPU it ran on.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_build_gives_the_baseline_bits() {
        assert!(
            std::arch::is_x86_feature_detected!("avx2"),
            "this test compares the AVX2 build with the baseline: run it on a CPU with AVX2"
        );
        for degree in 1..=3 {
            let mesh = Mesh::new(degree, 12, &[0.01, 0.002, 0.018], &[1.0, 2.0, 1.0], 0.3);
            let n = mesh.node_count();
            // Angles of a beam curled through several turns, so every quadrant is visited.
            let theta: Vec<f64> =
                (0..n).map(|i| 0.3 + 0.37 * i as f64 + (i as f64).sin()).collect();
            let points = mesh.elements.len() * mesh.points_per_element();
            let loads = LoadState {
                eigen_curvature: (0..mesh.elements.len()).map(|e| 3.0 - e as f64 * 0.4).collect(),
                field: (0..points).map(|q| [1e-3 * (q as f64).cos(), -2e-3]).collect(),
                tip_moment: 1e-4,
            };
            let stiffness: Vec<f64> =
                (0..mesh.elements.len()).map(|e| 1e-5 * (1.0 + e as f64)).collect();
            let (mut dispatched, mut baseline) = (mesh.new_assembly(), mesh.new_assembly());
            mesh.assemble(&theta, &stiffness, &loads, true, &mut dispatched);
            let job = AssemblyJob {
                theta: &theta,
                stiffness: &stiffness,
                loads: &loads,
                with_energy: true,
                out: &mut baseline,
                rows: None,
            };
            mesh.assemble_by_degree(trig::Baseline, job);
            assert_eq!(dispatched.energy.to_bits(), baseline.energy.to_bits(), "P{degree}");
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            // Assembling and factoring in one pass gives the bits of the two passes.
            let (mut fused, mut fused_factor) = (mesh.new_assembly(), Ldlt::empty());
            let (mut apart, mut apart_factor) = (mesh.new_assembly(), Ldlt::empty());
            let fused_ok =
                mesh.assemble_factored(&theta, &stiffness, &loads, &mut fused, &mut fused_factor);
            mesh.assemble(&theta, &stiffness, &loads, false, &mut apart);
            assert_eq!(fused_ok, apart.hessian.factor_shifted_into(0.0, &mut apart_factor));
            assert!(fused_ok, "P{degree}: this Hessian has a factorisation");
            assert_eq!(bits(&fused.gradient), bits(&apart.gradient), "P{degree}");
            assert_eq!(bits(fused_factor.pivots()), bits(apart_factor.pivots()), "P{degree}");
            let (mut x, mut y) = (fused.gradient.clone(), fused.gradient.clone());
            fused_factor.solve_in_place(&mut x);
            apart_factor.solve_in_place(&mut y);
            assert_eq!(bits(&x), bits(&y), "P{degree}");
            assert_eq!(bits(&dispatched.gradient), bits(&baseline.gradient), "P{degree}");
            let (h, g) =
                (dispatched.hessian.band_mut().to_vec(), baseline.hessian.band_mut().to_vec());
            assert_eq!(bits(&h), bits(&g), "P{degree}");
            let samples: Vec<f64> = (0..=50).map(|k| k as f64 * 0.03 / 50.0).collect();
            let flat =
                |p: Vec<[f64; 2]>| p.into_iter().flatten().map(f64::to_bits).collect::<Vec<_>>();
            assert_eq!(
                flat(mesh.positions_at(&theta, &samples)),
                flat(mesh.positions_at_portable(trig::Baseline, &theta, &samples)),
                "P{degree}"
            );
        }
    }

    #[test]
    fn arc_chord_matches_a_quarter_circle() {
        let c = arc_chord(0.0, std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);
        assert!((c[0] - 1.0).abs() < 1e-14 && (c[1] - 1.0).abs() < 1e-14);
    }
}
