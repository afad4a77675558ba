//! One cell of the plane-strain fabric: a bilinear quadrilateral with 2 x 2 Gauss points, each
//! carrying its effective Cauchy stress and FVF. Its nodal forces are the traction of its stress
//! through the control volumes of its nodes, int sigma_eff grad N dv, minus the pore pressure's
//! push (p - p_ref) dV/dx (the exact derivative of the cell's volume, so the pressure's work is
//! the pore-volume change that the flow sees). The stiffness is the tangent of both.

use serde::{Deserialize, Serialize};

use super::tensor::{
    det, from_voigt, inverse, log_spd, mul, rotation, rotation_angle, to_voigt, transpose, Mat2, IDENTITY,
};
use crate::dual::{Dual, Real};
use crate::law::{confinement, CompactionLaw};

/// State of one Gauss point: effective Cauchy stress (xx, yy, xy; tension positive, Pa) and FVF.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GaussPoint {
    pub stress: [f64; 3],
    pub fvf: f64,
}

/// Node positions of a cell (counter-clockwise) at the start of the increment, now, and
/// undeformed.
pub struct Corners {
    pub start: [[f64; 2]; 4],
    pub now: [[f64; 2]; 4],
    pub initial: [[f64; 2]; 4],
}

/// What a cell gives the assembly.
pub struct Response {
    /// Nodal forces (x, y per node).
    pub force: [f64; 8],
    pub stiffness: [[f64; 8]; 8],
    pub points: [GaussPoint; 4],
    /// Rotation angle of the increment at the cell centre (rad).
    pub rotation: f64,
    /// Smallest principal stretch since the undeformed state over the Gauss points.
    pub min_stretch: f64,
}

const CORNER_SIGNS: [[f64; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
const G: f64 = 0.577_350_269_189_625_8;

/// dN_a / d(xi, eta) at (xi, eta).
fn reference_gradients(xi: f64, eta: f64) -> [[f64; 2]; 4] {
    CORNER_SIGNS.map(|[sx, sy]| [0.25 * sx * (1.0 + sy * eta), 0.25 * sy * (1.0 + sx * xi)])
}

/// d x / d(xi, eta).
fn jacobian(x: &[[f64; 2]; 4], dn: &[[f64; 2]; 4]) -> Mat2 {
    let mut j = [[0.0; 2]; 2];
    for a in 0..4 {
        for i in 0..2 {
            for k in 0..2 {
                j[i][k] += x[a][i] * dn[a][k];
            }
        }
    }
    j
}

/// The material's stress at a Gauss point and its spatial tangent c_ijkl (the Truesdell rate
/// of the Cauchy stress per velocity gradient).
struct PointStress {
    stress: Mat2,
    fvf: f64,
    tangent: [[[[f64; 2]; 2]; 2]; 2],
}

/// Lame constants from Young's modulus and Poisson ratio.
fn lame(e: f64, nu: f64) -> (f64, f64) {
    (e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), 0.5 * e / (1.0 + nu))
}

/// The confined secant modulus `law.secant(fvf0, from, to)` as a function of `to`: with S
/// the law's stress at an FVF and dS/dFVF = tangent / FVF, d secant / d to = (tangent(to) -
/// secant) / (to ln(to / from)); the tiny-change branch (the tangent at the geometric mean m)
/// has slope tangent'(m) m / (2 to), tangent' by central differences (step 1e-4 m: its
/// error ~1e-8 relative, on a term that is itself of the order of the change, < 1e-6).
fn secant<T: Real>(law: &CompactionLaw, fvf0: f64, from: f64, to: T) -> T {
    let v = to.value();
    let value = law.secant(fvf0, from, v);
    let log = (v / from).ln();
    let slope = if log.abs() < 1e-6 {
        let m = (from * v).sqrt();
        let h = 1e-4 * m;
        (law.tangent(m + h) - law.tangent(m - h)) / (2.0 * h) * m / (2.0 * v)
    } else {
        (law.tangent(v) - value) / (v * log)
    };
    to.chain(value, slope)
}

/// Hypoelastic update over the increment dF: the incremental Green-Lagrange strain
/// dE = (dF^T dF - I) / 2, with its nonlinear part, mapped to the true (Hencky) strain
/// ln(I + 2 dE) / 2 that the law is written in, turned with the increment's rotation R;
/// sigma = R sigma_n R^T + lambda tr(de) I + 2 mu de with the confined secant modulus over the
/// FVF change (FVF = FVF_n / det dF), so a confined increment of any size follows the law.
/// Over [`Real`]: `hypoelastic` differentiates it.
fn hypoelastic_stress<T: Real>(
    law: &CompactionLaw,
    fvf0: f64,
    start: &GaussPoint,
    df: &[[T; 2]; 2],
) -> ([[T; 2]; 2], T) {
    let fvf = T::constant(start.fvf) / det(df);
    let nu = law.nu();
    let (lambda, mu) = lame(1.0 / confinement(nu), nu);
    let modulus = secant(law, fvf0, start.fvf, fvf);
    // (I + 2 dE = dF^T dF)
    let doubled = mul(&transpose(df), df);
    let lagrangian = log_spd(&doubled).map(|row| row.map(|v| v.scale(0.5)));
    let r = rotation(rotation_angle(df));
    let de = mul(&mul(&r, &lagrangian), &transpose(&r));
    let start_stress = from_voigt(&start.stress).map(|row| row.map(T::constant));
    let turned = mul(&mul(&r, &start_stress), &transpose(&r));
    let trace = de[0][0] + de[1][1];
    let stress = [0, 1].map(|i| {
        [0, 1].map(|j| turned[i][j] + modulus * (trace.scale(lambda * IDENTITY[i][j]) + de[i][j].scale(2.0 * mu)))
    });
    (stress, fvf)
}

/// The hypoelastic update (`hypoelastic_stress`) and its exact spatial tangent: with
/// A_ijkl = sum_m d sigma_ij / d dF_km dF_lm (the stress's rate per velocity gradient L, as
/// d dF = L dF), the Truesdell rate's c_ijkl = A_ijkl - delta_ik sigma_lj - sigma_il delta_jk
/// + sigma_ij delta_kl, so the element stiffness is the derivative of its forces.
fn hypoelastic(law: &CompactionLaw, fvf0: f64, start: &GaussPoint, df: &Mat2) -> PointStress {
    let dual: [[Dual<4>; 2]; 2] = [0, 1].map(|k| [0, 1].map(|m| Dual::variable(df[k][m], 2 * k + m, 1.0)));
    let (s, fvf) = hypoelastic_stress(law, fvf0, start, &dual);
    let stress: Mat2 = s.map(|row| row.map(|v| v.v));
    let d = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
    let mut tangent = [[[[0.0; 2]; 2]; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            for k in 0..2 {
                for l in 0..2 {
                    let a: f64 = (0..2).map(|m| s[i][j].d[2 * k + m] * df[l][m]).sum();
                    tangent[i][j][k][l] = a - d(i, k) * stress[l][j] - stress[i][l] * d(j, k) + stress[i][j] * d(k, l);
                }
            }
        }
    }
    PointStress { stress, fvf: fvf.v, tangent }
}

/// St. Venant-Kirchhoff from the total deformation gradient F: S = lambda tr(E) I + 2 mu E,
/// sigma = F S F^T / det F; tangent (lambda b_ij b_kl + mu (b_ik b_jl + b_il b_jk)) / det F,
/// b = F F^T.
fn st_venant_kirchhoff(e: f64, nu: f64, fvf0: f64, f: &Mat2) -> PointStress {
    let (lambda, mu) = lame(e, nu);
    let c = mul(&transpose(f), f);
    let green: Mat2 = [0, 1].map(|i| [0, 1].map(|j| 0.5 * (c[i][j] - IDENTITY[i][j])));
    let trace = green[0][0] + green[1][1];
    let s: Mat2 = [0, 1].map(|i| [0, 1].map(|j| lambda * trace * IDENTITY[i][j] + 2.0 * mu * green[i][j]));
    let j = det(f);
    let stress = mul(&mul(f, &s), &transpose(f)).map(|row| row.map(|v| v / j));
    let b = mul(f, &transpose(f));
    let mut tangent = [[[[0.0; 2]; 2]; 2]; 2];
    for i in 0..2 {
        for jj in 0..2 {
            for k in 0..2 {
                for l in 0..2 {
                    tangent[i][jj][k][l] =
                        (lambda * b[i][jj] * b[k][l] + mu * (b[i][k] * b[jj][l] + b[i][l] * b[jj][k])) / j;
                }
            }
        }
    }
    PointStress { stress, fvf: fvf0 / j, tangent }
}

/// Smallest principal stretch of F: sqrt of the smallest eigenvalue of F^T F.
fn min_stretch(f: &Mat2) -> f64 {
    let c = mul(&transpose(f), f);
    let mean = 0.5 * (c[0][0] + c[1][1]);
    let half_gap = (0.25 * (c[0][0] - c[1][1]).powi(2) + c[0][1] * c[0][1]).sqrt();
    (mean - half_gap).max(0.0).sqrt()
}

/// Forces and stiffness of the cell for its nodes `now`, with `start` the Gauss points at the
/// start of the increment and `dp` = p - p_ref its pore pressure; Err(det) when a Gauss point
/// inverts (det of d x / d(xi, eta) <= 0).
pub fn evaluate(
    law: &CompactionLaw,
    fvf0: f64,
    x: &Corners,
    start: &[GaussPoint],
    dp: f64,
    width: f64,
) -> Result<Response, f64> {
    let mut force = [0.0; 8];
    let mut stiffness = [[0.0; 8]; 8];
    let mut points = [GaussPoint::default(); 4];
    let mut smallest = f64::INFINITY;
    for q in 0..4 {
        let [sx, sy] = CORNER_SIGNS[q];
        let dn = reference_gradients(sx * G, sy * G);
        let j_now = jacobian(&x.now, &dn);
        let det_now = det(&j_now);
        if det_now.is_nan() || det_now <= 0.0 {
            return Err(det_now);
        }
        let total = mul(&j_now, &inverse(&jacobian(&x.initial, &dn)));
        smallest = smallest.min(min_stretch(&total));
        let point = match law {
            CompactionLaw::StVenantKirchhoff(l) => st_venant_kirchhoff(l.e, l.nu, fvf0, &total),
            _ => hypoelastic(law, fvf0, &start[q], &mul(&j_now, &inverse(&jacobian(&x.start, &dn)))),
        };
        // grad N_a = J^-T dN_a/d(xi, eta); Gauss weights are 1.
        let inv = inverse(&j_now);
        let grad: [[f64; 2]; 4] =
            dn.map(|d| [d[0] * inv[0][0] + d[1] * inv[1][0], d[0] * inv[0][1] + d[1] * inv[1][1]]);
        let weight = det_now * width;
        let s = &point.stress;
        for a in 0..4 {
            for i in 0..2 {
                force[2 * a + i] += weight * (s[i][0] * grad[a][0] + s[i][1] * grad[a][1]);
            }
        }
        for a in 0..4 {
            for b in 0..4 {
                let geometric: f64 = (0..2)
                    .flat_map(|j| (0..2).map(move |l| (j, l)))
                    .map(|(j, l)| grad[a][j] * s[j][l] * grad[b][l])
                    .sum();
                for i in 0..2 {
                    for k in 0..2 {
                        let mut v = if i == k { geometric } else { 0.0 };
                        for j in 0..2 {
                            for l in 0..2 {
                                v += grad[a][j] * point.tangent[i][j][k][l] * grad[b][l];
                            }
                        }
                        stiffness[2 * a + i][2 * b + k] += weight * v;
                    }
                }
            }
        }
        points[q] = GaussPoint { stress: to_voigt(s), fvf: point.fvf };
    }
    add_pressure(&x.now, dp * width, &mut force, Some(&mut stiffness));
    let centre = reference_gradients(0.0, 0.0);
    let rotation = rotation_angle(&mul(&jacobian(&x.now, &centre), &inverse(&jacobian(&x.start, &centre))));
    Ok(Response { force, stiffness, points, rotation, min_stretch: smallest })
}

/// Nodal forces of a cell whose Gauss points already carry `points` (an accepted state).
pub fn force_of(now: &[[f64; 2]; 4], points: &[GaussPoint], dp: f64, width: f64) -> [f64; 8] {
    let mut force = [0.0; 8];
    for q in 0..4 {
        let [sx, sy] = CORNER_SIGNS[q];
        let dn = reference_gradients(sx * G, sy * G);
        let j_now = jacobian(now, &dn);
        let inv = inverse(&j_now);
        let weight = det(&j_now) * width;
        let s = from_voigt(&points[q].stress);
        for a in 0..4 {
            let grad = [dn[a][0] * inv[0][0] + dn[a][1] * inv[1][0], dn[a][0] * inv[0][1] + dn[a][1] * inv[1][1]];
            for i in 0..2 {
                force[2 * a + i] += weight * (s[i][0] * grad[0] + s[i][1] * grad[1]);
            }
        }
    }
    add_pressure(now, dp * width, &mut force, None);
    force
}

/// The derivative of a cell's nodal forces with respect to its pore pressure: -width dA/dx_a
/// (its volume's derivative, negated).
pub fn pressure_push(x: &[[f64; 2]; 4], width: f64) -> [f64; 8] {
    let mut force = [0.0; 8];
    add_pressure(x, width, &mut force, None);
    force
}

/// The pore pressure's push -dp dA/dx_a, with A = (1/2) sum (x_a y_a+1 - x_a+1 y_a), and its
/// derivative.
fn add_pressure(x: &[[f64; 2]; 4], dp: f64, force: &mut [f64; 8], stiffness: Option<&mut [[f64; 8]; 8]>) {
    for a in 0..4 {
        let (next, prev) = ((a + 1) % 4, (a + 3) % 4);
        force[2 * a] -= dp * 0.5 * (x[next][1] - x[prev][1]);
        force[2 * a + 1] -= dp * 0.5 * (x[prev][0] - x[next][0]);
    }
    if let Some(k) = stiffness {
        for a in 0..4 {
            let (next, prev) = ((a + 1) % 4, (a + 3) % 4);
            k[2 * a][2 * next + 1] -= 0.5 * dp;
            k[2 * a][2 * prev + 1] += 0.5 * dp;
            k[2 * a + 1][2 * prev] -= 0.5 * dp;
            k[2 * a + 1][2 * next] += 0.5 * dp;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::law::{Hypoelastic, StVenantKirchhoff};

    fn cell(x: &[[f64; 2]; 4]) -> [[f64; 2]; 4] {
        *x
    }

    /// The stiffness is the derivative of the forces (central differences, step 1e-7 of the
    /// cell size: truncation ~1e-14, round-off ~1e-9 relative; bound 1e-6), for both kinds of
    /// law (the hypoelastic one's tangent exact since issue 11), a sheared and squeezed cell
    /// and a pore pressure.
    #[test]
    fn stiffness_is_the_derivative_of_the_forces() {
        let laws = [
            CompactionLaw::PowerLaw(Hypoelastic { e_ref: 1.0e6, fvf_ref: 0.5, nu: 0.3, exponent: 1.0 }),
            CompactionLaw::StVenantKirchhoff(StVenantKirchhoff { e: 1.0e6, nu: 0.3, fvf0: 0.25 }),
        ];
        let initial = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let start = [[0.0, 0.0], [1.0, 0.01], [1.02, 0.8], [0.01, 0.75]];
        let now = [[0.0, 0.0], [1.01, 0.02], [1.05, 0.7], [0.03, 0.72]];
        let points = [GaussPoint { stress: [-1.0e4, -3.0e5, 2.0e3], fvf: 0.32 }; 4];
        for law in &laws {
            let at = |x: &[[f64; 2]; 4]| {
                evaluate(
                    law,
                    0.25,
                    &Corners { start: cell(&start), now: cell(x), initial: cell(&initial) },
                    &points,
                    2.0e5,
                    0.5,
                )
                .expect("valid cell")
            };
            let base = at(&now);
            let scale = base.stiffness.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            let h = 1e-7;
            for b in 0..8 {
                let mut plus = now;
                let mut minus = now;
                plus[b / 2][b % 2] += h;
                minus[b / 2][b % 2] -= h;
                let (fp, fm) = (at(&plus).force, at(&minus).force);
                for a in 0..8 {
                    let fd = (fp[a] - fm[a]) / (2.0 * h);
                    let k = base.stiffness[a][b];
                    assert!((fd - k).abs() <= 1e-6 * scale, "{law:?} K[{a}][{b}] = {k} vs {fd}");
                }
            }
        }
    }

    #[test]
    fn a_uniform_pressure_alone_pushes_the_faces_out_with_p_times_their_length() {
        let law = CompactionLaw::PowerLaw(Hypoelastic { e_ref: 1.0e6, fvf_ref: 0.5, nu: 0.0, exponent: 1.0 });
        let x = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]];
        let points = [GaussPoint { stress: [0.0; 3], fvf: 0.25 }; 4];
        let r = evaluate(&law, 0.25, &Corners { start: x, now: x, initial: x }, &points, 1.0, 1.0).expect("valid");
        // Node 0 (bottom left) is pushed out by half of the left side (length 1) and half of the
        // bottom (length 2): holding it takes (0.5, 1).
        assert!((r.force[0] - 0.5).abs() < 1e-15 && (r.force[1] - 1.0).abs() < 1e-15, "{:?}", r.force);
        assert_eq!(force_of(&x, &points, 1.0, 1.0), r.force);
    }
}
