//! Every exact solution satisfies mass and momentum: finite-difference residuals fall as δ²
//! (ratio ≈ 4 when δ halves) and are small against the equation's own scale.
use mpfv_analytic::check::max_residuals;
use mpfv_analytic::compression::{HomogeneousCompression, WallImpact};
use mpfv_analytic::mms::{AxisAligned, GeneralizedVortex, Manufactured, Shear2d};
use mpfv_analytic::wave::{linear_validity_strain, ElasticWave1d, WaveKind};
use mpfv_analytic::{Elastic, ExactSolution, Model};

const MODELS: [Model; 3] = [
    Model::Hookean,
    Model::SaintVenantKirchhoff,
    Model::NeoHookean,
];

fn mat(model: Model) -> Elastic {
    Elastic::from_e_nu(model, 1.0e6, 0.3, 1000.0)
}

/// Residuals at δ and δ/2, normalised by `scale`; asserts O(δ²) decay and smallness.
fn assert_converging<S: ExactSolution<D>, const D: usize>(
    name: &str,
    s: &S,
    pts: &[[f64; D]],
    t: f64,
    dx: f64,
    dt: f64,
    scale: (f64, f64),
) {
    let (m1, p1) = max_residuals(s, pts, t, dx, dt);
    let (m2, p2) = max_residuals(s, pts, t, dx / 2.0, dt / 2.0);
    let (m1, m2, p1, p2) = (m1 / scale.0, m2 / scale.0, p1 / scale.1, p2 / scale.1);
    for (what, a, b) in [("mass", m1, m2), ("momentum", p1, p2)] {
        // Exact to round-off is also fine (a homogeneous state has zero residual at any δ).
        if a < 1e-8 {
            continue;
        }
        let ratio = a / b;
        assert!(
            (3.0..5.5).contains(&ratio),
            "{name} {what}: residual ratio {ratio:.2} ({a:.3e} -> {b:.3e}), expected ~4"
        );
        assert!(b < 1e-3, "{name} {what}: relative residual {b:.3e}");
    }
}

#[test]
fn waves_solve_the_equations() {
    for kind in [
        WaveKind::Standing,
        WaveKind::Travelling,
        WaveKind::FreeFree,
        WaveKind::FixedFree,
    ] {
        // Hookean: exact at a finite amplitude (strain 1%).
        let m = mat(Model::Hookean);
        let w = ElasticWave1d {
            kind,
            amplitude: 0.01 / (2.0 * std::f64::consts::PI),
            mode: 1,
            x0: 0.0,
            length: 1.0,
            material: m,
        };
        let c = m.p_wave_speed();
        let pts: Vec<[f64; 1]> = (1..10).map(|i| [i as f64 / 10.0 + 0.013]).collect();
        let t = 0.37 * w.period();
        let vs = w.amplitude * w.omega();
        let scale = (m.rho0 * vs * w.wavenumber(), m.rho0 * vs * w.omega());
        assert_converging(
            &format!("{kind:?} hookean"),
            &w,
            &pts,
            t,
            1e-3,
            1e-3 / c,
            scale,
        );
    }
}

/// For the nonlinear models the linear wave is exact only to O(strain): at the documented strain
/// amplitude for tolerance 1e-3 the relative momentum residual is below 1e-3 (and well above
/// truncation, so the test sees the model error, not the differences).
#[test]
fn linear_wave_validity_amplitude_holds_for_nonlinear_models() {
    for model in [Model::SaintVenantKirchhoff, Model::NeoHookean] {
        let m = mat(model);
        let strain = linear_validity_strain(&m, 1e-3);
        let k = 2.0 * std::f64::consts::PI;
        let w = ElasticWave1d {
            kind: WaveKind::Travelling,
            amplitude: strain / k,
            mode: 1,
            x0: 0.0,
            length: 1.0,
            material: m,
        };
        let pts: Vec<[f64; 1]> = (0..40).map(|i| [i as f64 / 40.0]).collect();
        let vs = w.amplitude * w.omega();
        let (_, p) = max_residuals(&w, &pts, 0.1 * w.period(), 1e-4, 1e-4 / m.p_wave_speed());
        let rel = p / (m.rho0 * vs * w.omega());
        assert!(
            rel < 1e-3 && rel > 1e-5,
            "{model:?}: relative residual {rel:.3e} at strain {strain:.3e}"
        );
        // Ten times the amplitude breaks the tolerance: the bound is not vacuous.
        let w10 = ElasticWave1d {
            amplitude: 10.0 * w.amplitude,
            ..w
        };
        let (_, p10) = max_residuals(&w10, &pts, 0.1 * w.period(), 1e-4, 1e-4 / m.p_wave_speed());
        assert!(p10 / (10.0 * m.rho0 * vs * w.omega()) > 1e-3, "{model:?}");
    }
}

#[test]
fn homogeneous_compression_is_exact_for_every_material() {
    for model in MODELS {
        let s = HomogeneousCompression {
            rate: -2.0,
            fixed_point: 0.0,
            material: mat(model),
        };
        let pts: Vec<[f64; 2]> = (0..8).map(|i| [0.05 + i as f64 * 0.1, 0.3]).collect();
        let (m, p) = max_residuals(&s, &pts, 0.2, 1e-3, 1e-4);
        // Linear in x and t: central differences are exact, residuals are round-off.
        assert!(
            m < 1e-6 * 1000.0 && p < 1e-6 * 1e6,
            "{model:?}: {m:.3e} {p:.3e}"
        );
        let st = ExactSolution::<2>::state(&s, &[0.5, 0.0], 0.2);
        assert!((st.rho - 1000.0 / 0.6).abs() < 1e-9);
        assert!((st.v[0] - (-2.0 * 0.5 / 0.6)).abs() < 1e-12);
    }
}

/// Rankine–Hugoniot in Eulerian form, checked on the state function itself: mass
/// [ρ(v − s)] = 0 and momentum [ρv(v − s) − σ11] = 0 across the shock of speed s.
#[test]
fn wall_impact_satisfies_jump_conditions() {
    for model in [Model::Hookean, Model::NeoHookean] {
        let m = mat(model);
        let imp = WallImpact {
            speed: 0.1 * m.p_wave_speed(),
            length: 1.0,
            material: m,
        };
        let u = imp.shock_speed();
        let t = 0.5 * imp.valid_until();
        let s = (u - imp.speed) * t / t; // Eulerian shock speed
        let xs = s * t;
        let (l, r) = (imp.state(&[xs - 1e-9], t), imp.state(&[xs + 1e-9], t));
        let jm = l.rho * (l.v[0] - s) - r.rho * (r.v[0] - s);
        let jp = (l.rho * l.v[0] * (l.v[0] - s) - l.sigma[0][0])
            - (r.rho * r.v[0] * (r.v[0] - s) - r.sigma[0][0]);
        assert!(jm.abs() < 1e-9 * m.rho0 * u, "{model:?} mass jump {jm:e}");
        assert!(
            jp.abs() < 1e-9 * m.rho0 * u * imp.speed,
            "{model:?} momentum jump {jp:e}"
        );
        assert!(
            l.rho / m.rho0 > 1.10,
            "{model:?}: density rises by 10% or more: {}",
            l.rho / m.rho0
        );
        if model == Model::Hookean {
            assert!((u - m.p_wave_speed()).abs() < 1e-9 * u);
        } else {
            // Neo-Hookean stiffens in compression: the shock outruns the sound speed.
            assert!(u > m.p_wave_speed());
        }
    }
}

#[test]
fn the_shearing_manufactured_motion_balances_and_has_shear_stress() {
    for model in MODELS {
        let m = mat(model);
        let c = (m.youngs_modulus() / m.rho0).sqrt();
        let s = Manufactured::<_, 2> {
            map: Shear2d { amplitude: 0.01, c },
            material: m,
        };
        let t = 0.3 / c;
        let pts: Vec<[f64; 2]> = (0..9)
            .map(|i| [0.07 + i as f64 * 0.1, 0.91 - i as f64 * 0.09])
            .collect();
        assert_converging(
            &format!("mms shear {model:?}"),
            &s,
            &pts,
            t,
            1e-3,
            1e-3 / c,
            (m.rho0 * 0.01 * c, m.rho0 * 0.01 * c * c),
        );
        // σ_xy of the order of the stress scale E·2πA (not round-off) where sin·cos terms live.
        let sxy = s.state(&[0.1, 0.3], t).sigma[0][1];
        assert!(
            sxy.abs() > 1e-3 * m.youngs_modulus() * 0.01,
            "{model:?}: σ_xy = {sxy}"
        );
    }
}

#[test]
fn manufactured_solutions_balance_with_their_body_force() {
    for model in MODELS {
        let m = mat(model);
        let c = (m.youngs_modulus() / m.rho0).sqrt();
        let aa = AxisAligned { amplitude: 0.01, c };
        let t = 0.3 / c;
        let scale_m = m.rho0 * 0.01 * c;
        let scale_p = m.rho0 * 0.01 * c * c;
        let s1 = Manufactured::<_, 1> {
            map: aa,
            material: m,
        };
        let pts1: Vec<[f64; 1]> = (0..9).map(|i| [0.07 + i as f64 * 0.1]).collect();
        assert_converging(
            &format!("mms 1d {model:?}"),
            &s1,
            &pts1,
            t,
            1e-3,
            1e-3 / c,
            (scale_m, scale_p),
        );
        let s2 = Manufactured::<_, 2> {
            map: aa,
            material: m,
        };
        let pts2: Vec<[f64; 2]> = (0..9)
            .map(|i| [0.07 + i as f64 * 0.1, 0.91 - i as f64 * 0.09])
            .collect();
        assert_converging(
            &format!("mms 2d {model:?}"),
            &s2,
            &pts2,
            t,
            1e-3,
            1e-3 / c,
            (scale_m, scale_p),
        );
        let s3 = Manufactured::<_, 3> {
            map: aa,
            material: m,
        };
        let pts3: Vec<[f64; 3]> = (0..5)
            .map(|i| [0.07 + i as f64 * 0.2, 0.3, 0.81 - i as f64 * 0.15])
            .collect();
        assert_converging(
            &format!("mms 3d {model:?}"),
            &s3,
            &pts3,
            t,
            1e-3,
            1e-3 / c,
            (scale_m, scale_p),
        );
        let v = GeneralizedVortex {
            amplitude: 0.5,
            half_period: 1.0,
            centre: [0.0, 0.0],
        };
        let sv = Manufactured::<_, 2> {
            map: v,
            material: m,
        };
        let ptsv: Vec<[f64; 2]> = (0..8)
            .map(|i| {
                let a = i as f64 * 0.7;
                let r = 0.8 + 0.05 * i as f64;
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        // Momentum scale: the stress divergence, μ A / (annulus half-width).
        assert_converging(
            &format!("vortex {model:?}"),
            &sv,
            &ptsv,
            0.4,
            1e-4,
            1e-4,
            (m.rho0 * 1.0, m.mu * 0.5 / 0.25),
        );
        for p in &ptsv {
            assert!(
                (sv.state(p, 0.4).rho - m.rho0).abs() < 1e-9 * m.rho0,
                "vortex is isochoric"
            );
        }
    }
}

/// The 1D axis-aligned body force against the closed form b = c²π² u (1 + 2/F²) for λ = 0,
/// μ = E/2 (neo-Hookean with ν = 0), c = sqrt(E/ρ0).
#[test]
fn mms_1d_body_force_matches_closed_form() {
    let e = 1.0e6;
    let m = Elastic::from_e_nu(Model::NeoHookean, e, 0.0, 1000.0);
    assert_eq!(m.lambda, 0.0);
    let c = (e / 1000.0_f64).sqrt();
    let a = 0.02;
    let s = Manufactured::<_, 1> {
        map: AxisAligned { amplitude: a, c },
        material: m,
    };
    for i in 0..20 {
        let xr = i as f64 / 20.0 + 0.01;
        let t = 0.013 * i as f64 / c;
        let p = s.at_reference(&[xr], t);
        let u = a * (2.0 * std::f64::consts::PI * xr).sin() * (c * std::f64::consts::PI * t).cos();
        let f = 1.0
            + 2.0
                * std::f64::consts::PI
                * a
                * (2.0 * std::f64::consts::PI * xr).cos()
                * (c * std::f64::consts::PI * t).cos();
        let closed = c * c * std::f64::consts::PI.powi(2) * u * (1.0 + 2.0 / (f * f));
        assert!(
            (p.b[0] - closed).abs() < 1e-9 * (1.0 + closed.abs()),
            "X = {xr}: {} vs {closed}",
            p.b[0]
        );
        // Eulerian evaluation finds the same material point.
        let back = s.reference_of(&p.state.x, t);
        assert!((back[0] - xr).abs() < 1e-13);
    }
}

/// Static uniaxial stress: lateral stress vanishes, and at small strain σ11 → E (a − 1) and the
/// lateral stretch → 1 − ν (a − 1); uniaxial strain at small strain gives σ11 → M (a − 1).
#[test]
fn static_uniaxial_states() {
    use mpfv_analytic::compression::{uniaxial_strain_stress, uniaxial_stress_state};
    use mpfv_analytic::tensor::M3;
    for model in MODELS {
        let m = mat(model);
        for a in [0.7, 0.95, 1.2] {
            let (b, s11) = uniaxial_stress_state(&m, a);
            let s = m
                .cauchy(&M3([[a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, b]]))
                .values();
            assert!(
                s[1][1].abs() < 1e-8 * s11.abs() && s[2][2].abs() < 1e-8 * s11.abs(),
                "{model:?} a={a}"
            );
            assert_eq!(s[0][0], s11);
        }
        let eps = 1e-6;
        let (b, s11) = uniaxial_stress_state(&m, 1.0 + eps);
        assert!(
            (s11 / (m.youngs_modulus() * eps) - 1.0).abs() < 1e-4,
            "{model:?}"
        );
        assert!(
            ((1.0 - b) / eps - m.poisson_ratio()).abs() < 1e-4,
            "{model:?}"
        );
        let s = uniaxial_strain_stress(&m, 1.0 - eps);
        assert!(
            (s[0][0] / (-m.p_wave_modulus() * eps) - 1.0).abs() < 1e-4,
            "{model:?}"
        );
    }
}

#[test]
fn rigid_rotation_is_exact_and_rigid() {
    use mpfv_analytic::rigid::RigidRotation;
    for model in MODELS {
        let s = RigidRotation {
            omega: 3.0,
            centre: [0.2, -0.1],
            material: mat(model),
        };
        let pts: Vec<[f64; 2]> = (0..12)
            .map(|k| {
                let a = k as f64 * 0.55;
                [
                    0.2 + 0.3 * a.cos() * (0.2 + 0.05 * k as f64),
                    -0.1 + 0.3 * a.sin(),
                ]
            })
            .collect();
        // v(x) is steady and linear and ρ constant: central differences are exact, so both
        // residuals are round-off (v·∇v = −ω²r is exactly the body force).
        let scale = (1000.0 * 3.0, 1000.0 * 9.0 * 0.3);
        assert_converging("rigid rotation", &s, &pts, 0.4, 1e-3, 1e-3, scale);
        for x in &pts {
            let p = s.state(x, 0.7);
            let back = s.state_at_reference(&p.X, 0.7);
            assert!((back.x[0] - x[0]).abs() < 1e-14 && (back.x[1] - x[1]).abs() < 1e-14);
            let f = p.F;
            let det = f[0][0] * f[1][1] - f[0][1] * f[1][0];
            assert!((det - 1.0).abs() < 1e-14, "det F = {det}");
        }
    }
}

/// The self-weight column: momentum balance with its gravity by finite differences (O(δ²)), a
/// stress-free top, and for the Hookean model the closed form (P linear in X, λ − 1 = P/M, so the
/// top moves by −ρ0 g H²/(2M) and any point by −(ρ0 g/M)(H s − s²/2), s = X − base), to
/// round-off. Eulerian and Lagrangian evaluations agree (x(X) inverts).
#[test]
fn self_weight_column_is_in_equilibrium() {
    use mpfv_analytic::compression::SelfWeightColumn;
    for model in MODELS {
        let material = Elastic::from_e_nu(model, 7.3e4, 0.3, 1000.0);
        let col = SelfWeightColumn {
            axis: 1,
            base: -0.2,
            height: 1.0,
            gravity: 9.81,
            material,
        };
        // About 10% compression at the base.
        let strain = 1.0 - col.stretch(-0.2);
        assert!((0.08..0.13).contains(&strain), "{model:?}: {strain}");
        assert!(col.axial_stress(0.8 - 1e-15).abs() < 1e-9);
        let top = col.position(0.8);
        let pts: Vec<[f64; 2]> = (1..10)
            .map(|k| [0.3, -0.2 + (top + 0.2) * k as f64 / 10.0])
            .collect();
        let scale = (1.0, material.rho0 * col.gravity);
        assert_converging(
            &format!("column {model:?}"),
            &col,
            &pts,
            0.0,
            1e-3,
            1e-3,
            scale,
        );
        for p in &pts {
            let s = ExactSolution::<2>::state(&col, p, 0.0);
            let back = ExactSolution::<2>::state_at_reference(&col, &s.X, 0.0);
            assert!((back.x[1] - p[1]).abs() < 1e-12, "{model:?} {p:?}");
            assert_eq!(back.x[0], p[0]);
            // σ along the axis equals the nominal stress at X (uniaxial strain).
            let rel = (s.sigma[1][1] - col.axial_stress(s.X[1])).abs() / scale.1;
            assert!(rel < 1e-9, "{model:?}: {rel}");
        }
        if model == Model::Hookean {
            let m = material.p_wave_modulus();
            let k = material.rho0 * col.gravity / m;
            for s in [0.1, 0.5, 1.0] {
                let u = col.position(-0.2 + s) - (-0.2 + s);
                let exact = -k * (s - 0.5 * s * s);
                assert!((u - exact).abs() < 1e-14, "{s}: {u} vs {exact}");
            }
            assert!((col.top_displacement() + 0.5 * k).abs() < 1e-14);
        }
        // Below the base: held, undeformed; above the top: carried with it.
        assert_eq!(col.position(-0.25), -0.25);
        assert!((col.reference_of(top + 0.1) - 0.9).abs() < 1e-12);
    }
}
