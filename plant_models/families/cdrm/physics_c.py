"""C source of the CDRM plant physics (pasted into every CDRM FMU as ``helpers_c``).

This is the plant's own, independent implementation of the CDRM physics of
``docs/families/cdrm.md`` — it shares no code
with the controller-side model in ``cdrm_cosim.families.cdrm``:

* rigid-body dynamics in body coordinates (Featherstone): the bias forces
  C(q, q̇)q̇ + G(q) by the recursive Newton-Euler algorithm with q̈ = 0 and the base
  accelerating at -g, the joint-space mass matrix M(q) by the composite-rigid-body
  algorithm, and q̈ = M⁻¹(τ - bias) by an LDLᵀ (square-root-free Cholesky) factorisation
  (a non-positive pivot is reported as an error);
* cable forces by virtual work on the segment lengths: every cable crossing of universal
  joint i has length d_i(q_2i-1, q_2i) = |R_i p - b|, the generalised force of a crossing
  carrying tension t_s is -t_s ∂d_i/∂q, and hole friction enters as a capstan factor
  exp(μ β sat(L̇/v_s)) per hole, accumulated from the drum side to the tip side (β the bend
  angle at the hole, L̇ the cable's dL/dt), so τ = -Σ_c t_c γ_c with state-only capstan
  gradients γ_c;
* for the Rosenbrock-W integrator of the cable levels: the analytic block ∂q̈/∂q̇ of the
  hole friction (through sat inside the slip band), cable damping and joint friction, and
  (I - hγJ)⁻¹ on the joint velocities; the state-only terms of an evaluation are cached in
  the FMU workspace between the outputs and the next step's Jacobian.

Indices are 0-based here: joint j = 0..ND-1 (even j pitch about ŷ, odd j yaw about ẑ),
body j is the body after joint j (even: the cross of universal joint j/2, odd: its link),
cable c = 3k + m drives universal joint k (0-based).  ``NJ`` is substituted per robot.
"""

from __future__ import annotations

import math

from plant_models.cable.fmu_parts import CABLE_C

HELPERS_C = r"""
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("O3", "no-math-errno") /* small fixed-size loops: unrolling pays; sqrt inline (errno unused) */
#endif
#define NJ @NJ@
#define ND (2 * NJ)
#define NC (3 * NJ)
#ifdef P_link_pitch /* arm physics (not in the drive unit) */
/* unit hole directions (cos, sin of the hole angle phi_kj = 2pi(j-1)/3 + 2pi(k-1)/(3N)) */
static const double cd_hole_cos[NC] = @HOLE_COS@;
static const double cd_hole_sin[NC] = @HOLE_SIN@;

static void cd_trig(const double *q, double *cq, double *sq)
{
    for (int j = 0; j < ND; ++j) { cq[j] = cos(q[j]); sq[j] = sin(q[j]); }
}

/* ---------- small 3-vector / 3x3 (row-major) helpers ---------- */
static void cd_cross(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

/* R = Ry(a) Rz(b) and its partial derivatives (from cos/sin of a, b); row-major 3x3 */
static void cd_ujoint(double ca, double sa, double cb, double sb, double R[9], double Ra[9], double Rb[9])
{
    R[0] = ca * cb;  R[1] = -ca * sb; R[2] = sa;
    R[3] = sb;       R[4] = cb;       R[5] = 0.0;
    R[6] = -sa * cb; R[7] = sa * sb;  R[8] = ca;
    Ra[0] = -sa * cb; Ra[1] = sa * sb;  Ra[2] = ca;
    Ra[3] = 0.0;      Ra[4] = 0.0;      Ra[5] = 0.0;
    Ra[6] = -ca * cb; Ra[7] = ca * sb;  Ra[8] = -sa;
    Rb[0] = -ca * sb; Rb[1] = -ca * cb; Rb[2] = 0.0;
    Rb[3] = cb;       Rb[4] = -sb;      Rb[5] = 0.0;
    Rb[6] = sa * sb;  Rb[7] = sa * cb;  Rb[8] = 0.0;
}

/* ---------- cable geometry: lengths, dL/dt, crossing gradients, hole bends ---------- */
typedef struct {
    double L[NC];          /* drum-to-anchor length (m) */
    double Ld[NC];         /* dL/dt (m/s) */
    double ga[NC][NJ];     /* d(crossing length)/d(pitch of joint i) (m/rad) */
    double gb[NC][NJ];     /* d(crossing length)/d(yaw of joint i) */
    double cdist[NC][NJ];  /* cos of the bend at the hole before crossing i */
    double cprox[NC][NJ];  /* cos of the bend at the hole after crossing i */
} cd_cables_t;

static void cd_cable_geometry(const double *p, const double *cq, const double *sq, const double *qd, cd_cables_t *cg)
{
    const double a = P_disc_offset, r = P_disc_radius, ell = P_link_pitch;
    for (int c = 0; c < NC; ++c) {
        const int k = c / 3;
        const double py = r * cd_hole_cos[c], pz = r * cd_hole_sin[c];
        double len = P_drum_to_base_length + k * (ell - 2.0 * a), ld = 0.0;
        for (int i = 0; i <= k; ++i) {
            /* R_i = Ry(al) Rz(be) applied to the hole h = (a, py, pz): w = Rz(be) h, R h = Ry(al) w,
               dR/dal h = Ry'(al) w, dR/dbe h = Ry(al) (-w1, w0, 0) */
            const double ca = cq[2 * i], sa = sq[2 * i], cb = cq[2 * i + 1], sb = sq[2 * i + 1];
            const double w0 = a * cb - py * sb, w1 = a * sb + py * cb;
            /* v = R_i h - (-a, py, pz), in the frame of link i-1 */
            const double v0 = ca * w0 + sa * pz + a, v1 = w1 - py, v2 = ca * pz - sa * w0 - pz;
            const double d = sqrt(v0 * v0 + v1 * v1 + v2 * v2), id = 1.0 / d;
            const double ga = (v0 * (ca * pz - sa * w0) - v2 * (ca * w0 + sa * pz)) * id;
            const double gb = (-v0 * ca * w1 + v1 * w0 + v2 * sa * w1) * id;
            len += d;
            ld += ga * qd[2 * i] + gb * qd[2 * i + 1];
            cg->ga[c][i] = ga;
            cg->gb[c][i] = gb;
            cg->cdist[c][i] = v0 * id;                                  /* x̂ of link i-1 vs v/d */
            cg->cprox[c][i] = (v0 * ca * cb + v1 * sb - v2 * sa * cb) * id; /* v/d vs R_i x̂ */
        }
        cg->L[c] = len;
        cg->Ld[c] = ld;
    }
}

#ifdef P_hole_coefficient
/* bend angle from its cosine: for c >= 0.95 (angles <= 0.318 rad) acos(c) = 2 asin(x),
   x^2 = (1 - c)/2 <= 0.025 (exact for c in [0.5, 1]), by the asin Taylor series through x^21
   (truncation < 1e-19 relative); libm otherwise */
static const double cd_asin_coef[11] = @ASIN_COEF@;
static double cd_acos(double c)
{
    if (c >= 0.95) {
        if (c >= 1.0) return 0.0;
        const double x2 = 0.5 * (1.0 - c);
        double s = cd_asin_coef[10];
        for (int n = 9; n >= 0; --n) s = s * x2 + cd_asin_coef[n];
        return 2.0 * sqrt(x2) * s;
    }
    return acos(c < -1.0 ? -1.0 : c);
}

/* Capstan-weighted crossing gradients of every cable (state-only; tensions enter linearly):
   gam_c = sum_i exp(e_c B_ci) d(d_i)/dq, e_c = mu sat(Ld_c/vs), B_ci the bend accumulated from
   the drum to crossing i, so the generalised cable force is tau = -sum_c t_c gam_c (virtual
   work on the segment lengths, t_c the drum-side tension).  phi_c = d gam_c / d Ld_c (through
   sat inside the slip band), for the Rosenbrock-W Jacobian.  Row c holds joints 0..2k+1.
   t (optional): only cables with t[c] != 0 are computed (the others are not used). */
static void cd_capstan(const double *p, const cd_cables_t *cg, const double *t, double gam[][ND], double phi[][ND])
{
    const double mu = P_hole_coefficient, vs = P_hole_slip_speed;
    double e[NC], de[NC], B[NC][NJ], ef[NC][NJ];
    int need[NC];
    /* exponents e_c = mu sat(Ld_c / vs) and which cables need their bends */
    for (int c = 0; c < NC; ++c) {
        double s = vs > 0.0 ? cg->Ld[c] / vs : (cg->Ld[c] > 0.0 ? 1.0 : (cg->Ld[c] < 0.0 ? -1.0 : 0.0));
        double dsdv = vs > 0.0 ? 1.0 / vs : 0.0; /* d sat / d Ld inside the band */
        if (s >= 1.0) { s = 1.0; dsdv = 0.0; }
        if (s <= -1.0) { s = -1.0; dsdv = 0.0; }
        e[c] = mu * s;
        de[c] = mu * dsdv;
        need[c] = (t == NULL || t[c] != 0.0) && (e[c] != 0.0 || (phi != NULL && de[c] != 0.0));
    }
    /* bends accumulated from the drum to the distal hole of each crossing (independent acos
       calls in one loop), then the capstan factors (independent exp calls) */
    for (int c = 0; c < NC; ++c) {
        if (!need[c]) continue;
        double bend = 0.0;
        for (int i = 0; i <= c / 3; ++i) {
            const double bd = cd_acos(cg->cdist[c][i]), bp = cd_acos(cg->cprox[c][i]);
            bend += bd;
            B[c][i] = bend;
            bend += bp;
        }
    }
    for (int c = 0; c < NC; ++c) {
        const int k = c / 3;
        if (need[c] && e[c] != 0.0)
            for (int i = 0; i <= k; ++i) ef[c][i] = exp(e[c] * B[c][i]);
        else
            for (int i = 0; i <= k; ++i) ef[c][i] = 1.0;
    }
    for (int c = 0; c < NC; ++c) {
        const int k = c / 3;
        if (t != NULL && t[c] == 0.0) continue;
        for (int i = 0; i <= k; ++i) {
            gam[c][2 * i] = ef[c][i] * cg->ga[c][i];
            gam[c][2 * i + 1] = ef[c][i] * cg->gb[c][i];
        }
        if (phi != NULL)
            for (int i = 0; i <= k; ++i) {
                const double f = need[c] ? de[c] * B[c][i] * ef[c][i] : 0.0;
                phi[c][2 * i] = f * cg->ga[c][i];
                phi[c][2 * i + 1] = f * cg->gb[c][i];
            }
    }
}

/* tau -= sum_c t_c gam_c; with A != NULL also A += d(tau)/d(qd) = -sum_c (t_c phi_c + dtdv_c gam_c) G_c^T,
   G_c = d(Ld_c)/d(qd) = (ga_c0, gb_c0, ..., ga_ck, gb_ck, 0, ...); dtdv_c = d t_c / d Ld_c. */
static void cd_cable_torques(const cd_cables_t *cg, const double gam[][ND], const double phi[][ND], const double *t,
                             const double *dtdv, double *tau, double *A)
{
    for (int c = 0; c < NC; ++c) {
        const int nk = 2 * (c / 3) + 2;
        const double t0 = t[c], dv = A != NULL ? dtdv[c] : 0.0;
        if (t0 != 0.0)
            for (int r = 0; r < nk; ++r) tau[r] -= t0 * gam[c][r];
        if (A == NULL || (t0 == 0.0 && dv == 0.0)) continue;
        for (int r = 0; r < nk; ++r) {
            const double wr = t0 * phi[c][r] + dv * gam[c][r];
            if (wr == 0.0) continue;
            double *Ar = A + r * ND;
            for (int i = 0; 2 * i < nk; ++i) {
                Ar[2 * i] -= wr * cg->ga[c][i];
                Ar[2 * i + 1] -= wr * cg->gb[c][i];
            }
        }
    }
}
#endif /* P_hole_coefficient */

/* ---------- rigid-body chain, world-frame spatial algebra ----------
   Spatial motion vectors (w, v) and forces (n, f) are in base coordinates about the base
   origin; a body's spatial inertia about the origin is (m, h = m c, I_O). */
typedef struct { double m, h[3], I[9]; } cd_inertia_t;

static void cd_inertia_add(cd_inertia_t *acc, double m, const double c[3], const double R[9], const double Id[3])
{
    /* R diag(Id) R^T + m (|c|^2 1 - c c^T) */
    const double cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    const int rot = Id[0] != 0.0 || Id[1] != 0.0 || Id[2] != 0.0; /* point masses: no rotational part */
    for (int r = 0; r < 3; ++r)
        for (int k = r; k < 3; ++k) {
            double v = rot ? Id[0] * R[3 * r] * R[3 * k] + Id[1] * R[3 * r + 1] * R[3 * k + 1]
                                 + Id[2] * R[3 * r + 2] * R[3 * k + 2]
                           : 0.0;
            v += m * ((r == k ? cc : 0.0) - c[r] * c[k]);
            acc->I[3 * r + k] += v;
            if (k != r) acc->I[3 * k + r] += v;
        }
    acc->m += m;
    acc->h[0] += m * c[0]; acc->h[1] += m * c[1]; acc->h[2] += m * c[2];
}

/* I * (w, v) = (I_O w + h x v, m v - h x w) */
static inline void cd_inertia_apply(const cd_inertia_t *in, const double x[6], double o[6])
{
    const double *I = in->I, *h = in->h;
    o[0] = I[0] * x[0] + I[1] * x[1] + I[2] * x[2] + h[1] * x[5] - h[2] * x[4];
    o[1] = I[3] * x[0] + I[4] * x[1] + I[5] * x[2] + h[2] * x[3] - h[0] * x[5];
    o[2] = I[6] * x[0] + I[7] * x[1] + I[8] * x[2] + h[0] * x[4] - h[1] * x[3];
    o[3] = in->m * x[3] - (h[1] * x[2] - h[2] * x[1]);
    o[4] = in->m * x[4] - (h[2] * x[0] - h[0] * x[2]);
    o[5] = in->m * x[5] - (h[0] * x[1] - h[1] * x[0]);
}

/* World kinematics of the chain: screw S_j = (w_j, p_j x w_j) of every joint and the body
   inertias about the base origin. */
typedef struct { double S[ND][6]; cd_inertia_t body[ND]; } cd_chain_t;

static void cd_chain(const double *p, const double *cq, const double *sq, cd_chain_t *ch)
{
    double R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, pos[3] = {0, 0, 0};
    const double ell = P_link_pitch;
    for (int j = 0; j < ND; ++j) {
        const double c = cq[j], s = sq[j];
        double Rn[9];
        double *S = ch->S[j];
        if (j % 2 == 0) {
            if (j > 0) { pos[0] += ell * R[0]; pos[1] += ell * R[3]; pos[2] += ell * R[6]; }
            S[0] = R[1]; S[1] = R[4]; S[2] = R[7]; /* world y axis of the parent */
            for (int r = 0; r < 3; ++r) { /* R Ry(q) */
                Rn[3 * r] = R[3 * r] * c - R[3 * r + 2] * s;
                Rn[3 * r + 1] = R[3 * r + 1];
                Rn[3 * r + 2] = R[3 * r] * s + R[3 * r + 2] * c;
            }
        } else {
            S[0] = R[2]; S[1] = R[5]; S[2] = R[8]; /* world z axis of the cross */
            for (int r = 0; r < 3; ++r) { /* R Rz(q) */
                Rn[3 * r] = R[3 * r] * c + R[3 * r + 1] * s;
                Rn[3 * r + 1] = -R[3 * r] * s + R[3 * r + 1] * c;
                Rn[3 * r + 2] = R[3 * r + 2];
            }
        }
        for (int e = 0; e < 9; ++e) R[e] = Rn[e];
        cd_cross(pos, S, S + 3);
        cd_inertia_t *b = &ch->body[j];
        b->m = 0.0; b->h[0] = b->h[1] = b->h[2] = 0.0;
        for (int e = 0; e < 9; ++e) b->I[e] = 0.0;
        if (j % 2 == 0) {
            double Id[3] = {P_cross_inertia(0), P_cross_inertia(1), P_cross_inertia(2)};
            cd_inertia_add(b, P_cross_mass, pos, R, Id);
        } else {
            double Id[3] = {P_link_inertia(0), P_link_inertia(1), P_link_inertia(2)};
            const double cx = P_link_com_offset;
            double com[3] = {pos[0] + cx * R[0], pos[1] + cx * R[3], pos[2] + cx * R[6]};
            cd_inertia_add(b, P_link_mass, com, R, Id);
            if (j == ND - 1 && P_payload_mass != 0.0) { /* point mass at the tip */
                double zero[3] = {0, 0, 0};
                double tip[3] = {pos[0] + ell * R[0], pos[1] + ell * R[3], pos[2] + ell * R[6]};
                cd_inertia_add(b, P_payload_mass, tip, R, zero);
            }
        }
    }
}

static double cd_dot6(const double a[6], const double b[6])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5];
}

/* bias = C(q,qd) qd + G(q) by Newton-Euler (qdd = 0, base accelerating at -g) */
static void cd_bias(const double *p, const cd_chain_t *ch, const double *qd, double *bias)
{
    double v[6] = {0, 0, 0, 0, 0, 0};
    double a[6] = {0, 0, 0, -P_gravity(0), -P_gravity(1), -P_gravity(2)};
    double f[ND][6];
    for (int j = 0; j < ND; ++j) {
        const double *S = ch->S[j];
        double sv[6], o[3], o2[3], Ia[6], Iv[6];
        for (int e = 0; e < 6; ++e) { sv[e] = S[e] * qd[j]; v[e] += sv[e]; }
        /* a += v x sv = (w x sw, w x sl + vl x sw) */
        cd_cross(v, sv, o); a[0] += o[0]; a[1] += o[1]; a[2] += o[2];
        cd_cross(v, sv + 3, o); cd_cross(v + 3, sv, o2);
        a[3] += o[0] + o2[0]; a[4] += o[1] + o2[1]; a[5] += o[2] + o2[2];
        cd_inertia_apply(&ch->body[j], a, Ia);
        cd_inertia_apply(&ch->body[j], v, Iv);
        /* f = I a + v x* (I v) = ... + (w x n + vl x fl, w x fl) */
        cd_cross(v, Iv, o); cd_cross(v + 3, Iv + 3, o2);
        f[j][0] = Ia[0] + o[0] + o2[0]; f[j][1] = Ia[1] + o[1] + o2[1]; f[j][2] = Ia[2] + o[2] + o2[2];
        cd_cross(v, Iv + 3, o);
        f[j][3] = Ia[3] + o[0]; f[j][4] = Ia[4] + o[1]; f[j][5] = Ia[5] + o[2];
    }
    for (int j = ND - 1; j >= 0; --j) {
        if (j < ND - 1) for (int e = 0; e < 6; ++e) f[j][e] += f[j + 1][e];
        bias[j] = cd_dot6(ch->S[j], f[j]);
    }
}

/* Mass matrix (row-major ND x ND) by composite rigid bodies: M_ij = S_i . (Ic_j S_j), i <= j */
static void cd_mass_matrix(const cd_chain_t *ch, double *M)
{
    cd_inertia_t ic = ch->body[ND - 1];
    for (int j = ND - 1; j >= 0; --j) {
        if (j < ND - 1) {
            const cd_inertia_t *b = &ch->body[j];
            ic.m += b->m;
            for (int e = 0; e < 3; ++e) ic.h[e] += b->h[e];
            for (int e = 0; e < 9; ++e) ic.I[e] += b->I[e];
        }
        double F[6];
        cd_inertia_apply(&ic, ch->S[j], F);
        for (int i = 0; i <= j; ++i) M[i * ND + j] = M[j * ND + i] = cd_dot6(ch->S[i], F);
    }
}

/* ---------- state-only terms of one evaluation (trig, cable geometry, M, bias) ---------- */
typedef struct {
    double cq[ND], sq[ND]; /* cos, sin of the joint angles */
    cd_cables_t cg;        /* cable geometry at (q, qd) */
    double M[ND * ND];     /* mass matrix (row-major) */
    double bias[ND];       /* C(q, qd) qd + G(q) */
#ifdef P_hole_coefficient
    double gam[NC][ND];    /* capstan-weighted cable gradients (cd_capstan) */
    double phi[NC][ND];    /* their derivative by Ld (cached terms only) */
#endif
} cd_terms_t;

static void cd_terms(const double *p, const double *q, const double *qd, cd_terms_t *st, int cables)
{
    cd_chain_t ch;
    cd_trig(q, st->cq, st->sq);
    if (cables) cd_cable_geometry(p, st->cq, st->sq, qd, &st->cg);
    cd_chain(p, st->cq, st->sq, &ch);
    cd_bias(p, &ch, qd, st->bias);
    cd_mass_matrix(&ch, st->M);
}

/* qdd = M^-1 (tau - bias - F_v qd) by an L D L^T factorisation (Cholesky without square
   roots); tau holds the applied (joint or cable) torques.
   Returns 0 on success, 1 if M is not positive definite (pivot index in *bad). */
static int cd_qdd(const double *p, const cd_terms_t *st, const double *qd, const double *tau, double *qdd, int *bad)
{
    double M[ND * ND], b[ND], inv[ND], y[ND];
    memcpy(M, st->M, sizeof M);
    for (int j = 0; j < ND; ++j) b[j] = tau[j] - st->bias[j] - P_joint_viscous * qd[j];
    /* M = L D L^T in place (unit lower L below the diagonal, D on it); inv = 1 / D.
       A non-positive pivot D_j means M is not positive definite. */
    for (int j = 0; j < ND; ++j) {
        double ld[ND]; /* L_jk D_k */
        double s = M[j * ND + j];
        for (int k = 0; k < j; ++k) { ld[k] = M[j * ND + k] * M[k * ND + k]; s -= ld[k] * M[j * ND + k]; }
        if (!(s > 0.0)) { *bad = j; return 1; }
        M[j * ND + j] = s;
        inv[j] = 1.0 / s;
        for (int i = j + 1; i < ND; ++i) {
            double t = M[i * ND + j];
            for (int k = 0; k < j; ++k) t -= M[i * ND + k] * ld[k];
            M[i * ND + j] = t * inv[j];
        }
    }
    for (int i = 0; i < ND; ++i) { /* L y = b */
        double s = b[i];
        for (int k = 0; k < i; ++k) s -= M[i * ND + k] * y[k];
        y[i] = s;
    }
    for (int i = ND - 1; i >= 0; --i) { /* L^T x = D^-1 y */
        double s = y[i] * inv[i];
        for (int k = i + 1; k < ND; ++k) s -= M[k * ND + i] * qdd[k];
        qdd[i] = s;
    }
    return 0;
}

/* Cache of cd_terms in the FMU workspace after the W-method factors: outputs_c fills it at the
   end of a step and the next substep's jacobian_c finds it when (p, x) are bitwise equal (the
   terms, including the capstan gradients of every cable, depend on p and x only), so the
   state-only work is not done twice.  A miss recomputes,
   so results never depend on the cache (it is not part of the FMU state). */
typedef struct {
    double valid;
    double key[FMUGEN_NP + FMUGEN_NX];
    cd_terms_t st;
    double memo_valid;    /* qdd of the cached terms for the tensions memo_t (cd_qdd_memo) */
    double memo_t[NC];
    double memo_qdd[ND];
} cd_cache_t;

#define CD_RW_WORKSPACE (ND * ND)
typedef char cd_workspace_size_check[(sizeof(cd_cache_t) + sizeof(double) * CD_RW_WORKSPACE
                                      <= sizeof(double) * FMUGEN_NW) ? 1 : -1];

static const cd_terms_t *cd_terms_cached(const double *p, const double *x, const double *q, const double *qd,
                                         double *w)
{
    cd_cache_t *cc = (cd_cache_t *)(w + CD_RW_WORKSPACE);
    if (cc->valid == 1.0 && memcmp(cc->key, p, sizeof(double) * FMUGEN_NP) == 0
        && memcmp(cc->key + FMUGEN_NP, x, sizeof(double) * FMUGEN_NX) == 0)
        return &cc->st;
    cd_terms(p, q, qd, &cc->st, 1);
#ifdef P_hole_coefficient
    cd_capstan(p, &cc->st.cg, NULL, cc->st.gam, cc->st.phi); /* every cable: tensions may change */
#endif
    memcpy(cc->key, p, sizeof(double) * FMUGEN_NP);
    memcpy(cc->key + FMUGEN_NP, x, sizeof(double) * FMUGEN_NX);
    cc->valid = 1.0;
    cc->memo_valid = 0.0;
    return &cc->st;
}

/* cd_qdd for the cached terms (st from cd_terms_cached) and cable torques tau = -sum t_c gam_c:
   the result of the last call is reused when the tensions t are bitwise equal (tau then is too),
   e.g. the motor-cable outputs at the end of a step and the next step's jacobian_c. */
static int cd_qdd_memo(const double *p, double *w, const cd_terms_t *st, const double *qd, const double *t,
                       const double *tau, double *qdd, int *bad)
{
    cd_cache_t *cc = (cd_cache_t *)(w + CD_RW_WORKSPACE);
    if (cc->memo_valid == 1.0 && memcmp(cc->memo_t, t, sizeof(double) * NC) == 0) {
        memcpy(qdd, cc->memo_qdd, sizeof(double) * ND);
        return 0;
    }
    if (cd_qdd(p, st, qd, tau, qdd, bad)) return 1;
    memcpy(cc->memo_t, t, sizeof(double) * NC);
    memcpy(cc->memo_qdd, qdd, sizeof(double) * ND);
    cc->memo_valid = 1.0;
    return 0;
}

/* ---------- Rosenbrock-W Jacobian: J = d(qdd)/d(qd) ~ M^-1 (A - F_v 1) on the joint-velocity block ----------
   A = d(tau_cable)/d(qd) from cd_cable_forces_jac (hole friction inside its slip band, cable
   damping), F_v the joint viscous friction; Coriolis terms and every other block of J are
   left out (a W-method keeps its order with any J).  (I - hg J)^-1 v leaves all other state
   components unchanged and solves (M - hg (A - F_v 1)) z = M v on the joint velocities.
   Workspace: G = (M - hg (A - F_v 1))^-1 M (ND*ND, row-major) = CD_RW_WORKSPACE doubles. */
static int cd_rw_prepare(const double *p, const double *M, const double *A, double hg, double *w)
{
    double LU[ND * ND], *G = w;
    int piv[ND];
    for (int e = 0; e < ND * ND; ++e) LU[e] = M[e] - hg * A[e];
    for (int i = 0; i < ND; ++i) LU[i * ND + i] += hg * P_joint_viscous;
    for (int j = 0; j < ND; ++j) { /* LU with partial pivoting */
        int r = j;
        double big = fabs(LU[j * ND + j]);
        for (int i = j + 1; i < ND; ++i)
            if (fabs(LU[i * ND + j]) > big) { big = fabs(LU[i * ND + j]); r = i; }
        if (!(big > 0.0) || !isfinite(big)) return 1;
        piv[j] = r;
        if (r != j)
            for (int e = 0; e < ND; ++e) { double t = LU[j * ND + e]; LU[j * ND + e] = LU[r * ND + e]; LU[r * ND + e] = t; }
        const double inv = 1.0 / LU[j * ND + j];
        for (int i = j + 1; i < ND; ++i) {
            const double f = LU[i * ND + j] * inv;
            LU[i * ND + j] = f;
            for (int e = j + 1; e < ND; ++e) LU[i * ND + e] -= f * LU[j * ND + e];
        }
    }
    memcpy(G, M, sizeof(double) * ND * ND); /* G = U^-1 L^-1 P M (P: all row swaps first) */
    for (int j = 0; j < ND; ++j) {
        const int r = piv[j];
        if (r != j)
            for (int e = 0; e < ND; ++e) { double t = G[j * ND + e]; G[j * ND + e] = G[r * ND + e]; G[r * ND + e] = t; }
    }
    for (int j = 0; j < ND; ++j) {
        for (int i = j + 1; i < ND; ++i) {
            const double f = LU[i * ND + j];
            for (int e = 0; e < ND; ++e) G[i * ND + e] -= f * G[j * ND + e];
        }
    }
    for (int i = ND - 1; i >= 0; --i) {
        for (int k = i + 1; k < ND; ++k) {
            const double f = LU[i * ND + k];
            for (int e = 0; e < ND; ++e) G[i * ND + e] -= f * G[k * ND + e];
        }
        const double inv = 1.0 / LU[i * ND + i];
        for (int e = 0; e < ND; ++e) G[i * ND + e] *= inv;
    }
    return 0;
}

/* v (joint-velocity block) <- (M - hg (A - F_v 1))^-1 M v = G v */
static void cd_rw_solve(const double *w, double *v)
{
    double z[ND];
    for (int i = 0; i < ND; ++i) {
        double s = 0.0;
        for (int k = 0; k < ND; ++k) s += w[i * ND + k] * v[k];
        z[i] = s;
    }
    memcpy(v, z, sizeof z);
}

/* tip position in the base frame: joint centres advance by ell along each link's x axis */
static void cd_tip_position(const double *p, const double *cq, const double *sq, double tip[3])
{
    double Rc[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, pos[3] = {0, 0, 0};
    for (int i = 0; i < NJ; ++i) {
        double R[9], Ra[9], Rb[9], T[9];
        cd_ujoint(cq[2 * i], sq[2 * i], cq[2 * i + 1], sq[2 * i + 1], R, Ra, Rb);
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c)
                T[3 * r + c] = Rc[3 * r] * R[c] + Rc[3 * r + 1] * R[3 + c] + Rc[3 * r + 2] * R[6 + c];
        for (int e = 0; e < 9; ++e) Rc[e] = T[e];
        pos[0] += P_link_pitch * Rc[0];
        pos[1] += P_link_pitch * Rc[3];
        pos[2] += P_link_pitch * Rc[6];
    }
    tip[0] = pos[0]; tip[1] = pos[1]; tip[2] = pos[2];
}

static int cd_all_finite(const double *v, int n)
{
    for (int i = 0; i < n; ++i) if (!isfinite(v[i])) return 0;
    return 1;
}

#endif /* P_link_pitch */
"""


def hole_angles(n_joints: int) -> list[float]:
    """φ_kj = 2π(j-1)/3 + 2π(k-1)/(3N) for cable c = 3(k-1) + (j-1) (docs/families/cdrm.md)."""
    return [2 * math.pi * j / 3 + 2 * math.pi * k / (3 * n_joints) for k in range(n_joints) for j in range(3)]


def asin_coefficients(n: int = 11) -> list[float]:
    """Taylor coefficients of asin(x)/x in powers of x^2: (2k)! / (4^k (k!)^2 (2k+1))."""
    return [math.factorial(2 * k) / (4**k * math.factorial(k) ** 2 * (2 * k + 1)) for k in range(n)]


def workspace_size(n_joints: int, n_params: int, n_states: int) -> int:
    """Doubles of FMU workspace used by the arm physics: W-method factors + the terms cache
    (checked against sizeof in C at compile time)."""
    nd, nc = 2 * n_joints, 3 * n_joints
    rw = nd * nd
    terms = 2 * nd + (2 * nc + 4 * nc * n_joints) + nd * nd + nd + 2 * nc * nd
    return rw + 1 + n_params + n_states + terms + 1 + nc + nd


def helpers_c(n_joints: int) -> str:
    """The physics helpers for a CDRM with ``n_joints`` universal joints, and the shared cable C
    (elastic cable, motor law)."""
    phi = hole_angles(n_joints)
    cos_ = "{" + ", ".join(repr(math.cos(x)) for x in phi) + "}"
    sin_ = "{" + ", ".join(repr(math.sin(x)) for x in phi) + "}"
    asin_ = "{" + ", ".join(repr(c) for c in asin_coefficients()) + "}"
    return (HELPERS_C.replace("@NJ@", str(int(n_joints))).replace("@HOLE_COS@", cos_)
            .replace("@HOLE_SIN@", sin_).replace("@ASIN_COEF@", asin_)) + CABLE_C
