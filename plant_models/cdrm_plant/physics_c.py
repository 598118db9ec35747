"""C source of the CDRM plant physics (pasted into every CDRM FMU as ``helpers_c``).

This is the plant's own, independent implementation of MODELS.md §1 — it shares no code
with the controller-side model in ``cdrm_cosim.models``:

* rigid-body dynamics in body coordinates (Featherstone): the bias forces
  C(q, q̇)q̇ + G(q) by the recursive Newton-Euler algorithm with q̈ = 0 and the base
  accelerating at -g, the joint-space mass matrix M(q) by the composite-rigid-body
  algorithm, and q̈ = M⁻¹(τ - bias) by a Cholesky factorisation (a non-positive pivot is
  reported as an error);
* cable forces by virtual work on the segment lengths: every cable crossing of universal
  joint i has length d_i(q_2i-1, q_2i) = |R_i p - b|, the generalised force of a crossing
  carrying tension t_s is -t_s ∂d_i/∂q, and hole friction enters as a capstan factor
  exp(μ β sat(L̇/v_s)) per hole, accumulated from the drum side to the tip side (β the bend
  angle at the hole, L̇ the cable's dL/dt).

Indices are 0-based here: joint j = 0..ND-1 (even j pitch about ŷ, odd j yaw about ẑ),
body j is the body after joint j (even: the cross of universal joint j/2, odd: its link),
cable c = 3k + m drives universal joint k (0-based).  ``NJ`` is substituted per robot.
"""

from __future__ import annotations

HELPERS_C = r"""
#define NJ @NJ@
#define ND (2 * NJ)
#define NC (3 * NJ)
#ifdef P_link_pitch /* arm physics (not in the drive unit) */

/* ---------- small 3-vector / 3x3 (row-major) helpers ---------- */
static void cd_cross(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

/* R = Ry(a) Rz(b) and its partial derivatives; row-major 3x3 */
static void cd_ujoint(double a, double b, double R[9], double Ra[9], double Rb[9])
{
    double ca = cos(a), sa = sin(a), cb = cos(b), sb = sin(b);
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

static void cd_cable_geometry(const double *p, const double *q, const double *qd, cd_cables_t *cg)
{
    double R[NJ][9], Ra[NJ][9], Rb[NJ][9];
    const double a = P_disc_offset, r = P_disc_radius, ell = P_link_pitch;
    for (int i = 0; i < NJ; ++i) cd_ujoint(q[2 * i], q[2 * i + 1], R[i], Ra[i], Rb[i]);
    for (int c = 0; c < NC; ++c) {
        const int k = c / 3;
        const double py = r * cos(P_hole_angle(c)), pz = r * sin(P_hole_angle(c));
        double len = P_drum_to_base_length + k * (ell - 2.0 * a), ld = 0.0;
        for (int i = 0; i <= k; ++i) {
            const double *Ri = R[i], *A = Ra[i], *B = Rb[i];
            /* v = R_i (a, py, pz) - (-a, py, pz), in the frame of link i-1 */
            double v0 = Ri[0] * a + Ri[1] * py + Ri[2] * pz + a;
            double v1 = Ri[3] * a + Ri[4] * py + Ri[5] * pz - py;
            double v2 = Ri[6] * a + Ri[7] * py + Ri[8] * pz - pz;
            double d = sqrt(v0 * v0 + v1 * v1 + v2 * v2);
            double ga = (v0 * (A[0] * a + A[1] * py + A[2] * pz) + v1 * (A[3] * a + A[4] * py + A[5] * pz)
                         + v2 * (A[6] * a + A[7] * py + A[8] * pz)) / d;
            double gb = (v0 * (B[0] * a + B[1] * py + B[2] * pz) + v1 * (B[3] * a + B[4] * py + B[5] * pz)
                         + v2 * (B[6] * a + B[7] * py + B[8] * pz)) / d;
            len += d;
            ld += ga * qd[2 * i] + gb * qd[2 * i + 1];
            cg->ga[c][i] = ga;
            cg->gb[c][i] = gb;
            cg->cdist[c][i] = v0 / d;                                    /* x̂ of link i-1 vs v/d */
            cg->cprox[c][i] = (v0 * Ri[0] + v1 * Ri[3] + v2 * Ri[6]) / d; /* v/d vs R_i x̂ */
        }
        cg->L[c] = len;
        cg->Ld[c] = ld;
    }
}

#ifdef P_hole_coefficient
static double cd_acos(double c) { return acos(c > 1.0 ? 1.0 : (c < -1.0 ? -1.0 : c)); }

/* tau += -sum over crossings of t_segment * d(crossing length)/dq  (virtual work);
   t: drum-side tensions (N, >= 0).  Capstan factor exp(mu*beta*sat(Ld/vs)) per hole. */
static void cd_cable_forces(const double *p, const cd_cables_t *cg, const double *t, double *tau)
{
    const double mu = P_hole_coefficient, vs = P_hole_slip_speed;
    for (int c = 0; c < NC; ++c) {
        const int k = c / 3;
        const double t0 = t[c];
        if (t0 == 0.0) continue;
        double s = vs > 0.0 ? cg->Ld[c] / vs : (cg->Ld[c] > 0.0 ? 1.0 : (cg->Ld[c] < 0.0 ? -1.0 : 0.0));
        if (s > 1.0) s = 1.0;
        if (s < -1.0) s = -1.0;
        const double e = mu * s;
        double bend = 0.0;
        for (int i = 0; i <= k; ++i) {
            double ts = t0;
            if (e != 0.0) {
                bend += cd_acos(cg->cdist[c][i]);
                ts = t0 * exp(e * bend);
                bend += cd_acos(cg->cprox[c][i]);
            }
            tau[2 * i] -= ts * cg->ga[c][i];
            tau[2 * i + 1] -= ts * cg->gb[c][i];
        }
    }
}
#endif /* P_hole_coefficient */

/* ---------- rigid-body chain ---------- */
/* Body j spatial inertia about its own origin: mass m, first moment h = m*com, rotational I. */
static void cd_body_inertia(const double *p, int j, double *m, double h[3], double I[9])
{
    for (int e = 0; e < 9; ++e) I[e] = 0.0;
    h[0] = h[1] = h[2] = 0.0;
    if (j % 2 == 0) {
        *m = P_cross_mass;
        I[0] = P_cross_inertia(0); I[4] = P_cross_inertia(1); I[8] = P_cross_inertia(2);
    } else {
        const double mL = P_link_mass, cx = P_link_com_offset;
        *m = mL;
        h[0] = mL * cx;
        I[0] = P_link_inertia(0);
        I[4] = P_link_inertia(1) + mL * cx * cx;
        I[8] = P_link_inertia(2) + mL * cx * cx;
        if (j == ND - 1 && P_payload_mass != 0.0) { /* point mass at the tip, (ell, 0, 0) */
            const double mp = P_payload_mass, ell = P_link_pitch;
            *m += mp;
            h[0] += mp * ell;
            I[4] += mp * ell * ell;
            I[8] += mp * ell * ell;
        }
    }
}

/* Joint j transform parent -> body j: E = Rot(axis, q)^T (row-major), r = origin of body j in
   parent coordinates (only along x, r = ell for the pitch joints of universal joints 2..NJ). */
typedef struct { double E[ND][9]; double rx[ND]; } cd_chain_t;

static void cd_chain(const double *p, const double *q, cd_chain_t *ch)
{
    for (int j = 0; j < ND; ++j) {
        double c = cos(q[j]), s = sin(q[j]);
        double *E = ch->E[j];
        if (j % 2 == 0) { /* Ry(q)^T */
            E[0] = c;  E[1] = 0.0; E[2] = -s;
            E[3] = 0.0; E[4] = 1.0; E[5] = 0.0;
            E[6] = s;  E[7] = 0.0; E[8] = c;
        } else {          /* Rz(q)^T */
            E[0] = c;  E[1] = s;   E[2] = 0.0;
            E[3] = -s; E[4] = c;   E[5] = 0.0;
            E[6] = 0.0; E[7] = 0.0; E[8] = 1.0;
        }
        ch->rx[j] = (j % 2 == 0 && j > 0) ? P_link_pitch : 0.0;
    }
}

static void cd_mv(const double E[9], const double v[3], double o[3])
{
    o[0] = E[0] * v[0] + E[1] * v[1] + E[2] * v[2];
    o[1] = E[3] * v[0] + E[4] * v[1] + E[5] * v[2];
    o[2] = E[6] * v[0] + E[7] * v[1] + E[8] * v[2];
}

static void cd_mtv(const double E[9], const double v[3], double o[3])
{
    o[0] = E[0] * v[0] + E[3] * v[1] + E[6] * v[2];
    o[1] = E[1] * v[0] + E[4] * v[1] + E[7] * v[2];
    o[2] = E[2] * v[0] + E[5] * v[1] + E[8] * v[2];
}

/* motion vector (w, v) from parent to child coordinates: w' = E w, v' = E (v - r x w) */
static void cd_xmotion(const double E[9], double rx, const double in[6], double out[6])
{
    double t[3] = {in[3], in[4] + rx * in[2], in[5] - rx * in[1]}; /* v - r x w, r = (rx,0,0) */
    cd_mv(E, in, out);
    cd_mv(E, t, out + 3);
}

/* force vector (n, f) from child to parent coordinates: f' = E^T f, n' = E^T n + r x f' */
static void cd_xforce_t(const double E[9], double rx, const double in[6], double out[6])
{
    cd_mtv(E, in + 3, out + 3);
    cd_mtv(E, in, out);
    out[1] += -rx * out[5];
    out[2] += rx * out[4];
}

/* bias[j] = (C(q,qd) qd + G(q))_j by RNEA with qdd = 0 and base acceleration -g */
static void cd_bias(const double *p, const cd_chain_t *ch, const double *qd, double *bias)
{
    double v[ND][6], f[ND][6];
    double vp[6] = {0, 0, 0, 0, 0, 0};
    double ap[6] = {0, 0, 0, -P_gravity(0), -P_gravity(1), -P_gravity(2)};
    for (int j = 0; j < ND; ++j) {
        const int ax = (j % 2 == 0) ? 1 : 2;
        double *vj = v[j], aj[6], m, h[3], I[9];
        cd_xmotion(ch->E[j], ch->rx[j], vp, vj);
        vj[ax] += qd[j];
        cd_xmotion(ch->E[j], ch->rx[j], ap, aj);
        /* + v_j x (S qd_j): (w x e, v x e) * qd */
        {
            double e[3] = {0, 0, 0}, o[3];
            e[ax] = qd[j];
            cd_cross(vj, e, o);
            aj[0] += o[0]; aj[1] += o[1]; aj[2] += o[2];
            cd_cross(vj + 3, e, o);
            aj[3] += o[0]; aj[4] += o[1]; aj[5] += o[2];
        }
        cd_body_inertia(p, j, &m, h, I);
        /* I * x = (I w + h x v, m v - h x w) */
        double Ia[6], Iv[6], t3[3], t4[3];
        cd_mv(I, aj, Ia); cd_cross(h, aj + 3, t3);
        cd_cross(h, aj, t4);
        Ia[0] += t3[0]; Ia[1] += t3[1]; Ia[2] += t3[2];
        Ia[3] = m * aj[3] - t4[0]; Ia[4] = m * aj[4] - t4[1]; Ia[5] = m * aj[5] - t4[2];
        cd_mv(I, vj, Iv); cd_cross(h, vj + 3, t3);
        cd_cross(h, vj, t4);
        Iv[0] += t3[0]; Iv[1] += t3[1]; Iv[2] += t3[2];
        Iv[3] = m * vj[3] - t4[0]; Iv[4] = m * vj[4] - t4[1]; Iv[5] = m * vj[5] - t4[2];
        /* v x* (I v) = (w x n + v x f, w x f) */
        double o1[3], o2[3], o3[3];
        cd_cross(vj, Iv, o1);
        cd_cross(vj + 3, Iv + 3, o2);
        cd_cross(vj, Iv + 3, o3);
        for (int e = 0; e < 3; ++e) {
            f[j][e] = Ia[e] + o1[e] + o2[e];
            f[j][3 + e] = Ia[3 + e] + o3[e];
        }
        for (int e = 0; e < 6; ++e) { vp[e] = vj[e]; ap[e] = aj[e]; }
    }
    for (int j = ND - 1; j >= 0; --j) {
        const int ax = (j % 2 == 0) ? 1 : 2;
        bias[j] = f[j][ax];
        if (j > 0) {
            double fp[6];
            cd_xforce_t(ch->E[j], ch->rx[j], f[j], fp);
            for (int e = 0; e < 6; ++e) f[j - 1][e] += fp[e];
        }
    }
}

/* Mass matrix (full, row-major ND x ND) by the composite-rigid-body algorithm. */
static void cd_mass_matrix(const double *p, const cd_chain_t *ch, double *M)
{
    double cm[ND], ch_[ND][3], cI[ND][9];
    for (int j = 0; j < ND; ++j) cd_body_inertia(p, j, &cm[j], ch_[j], cI[j]);
    /* composite inertias, tip to base: Ic_{j-1} += X_j^T Ic_j X_j */
    for (int j = ND - 1; j > 0; --j) {
        const double *E = ch->E[j];
        const double m = cm[j], rx = ch->rx[j];
        double hp[3], T[9], Ip[9];
        cd_mtv(E, ch_[j], hp); /* E^T h */
        /* Ip = E^T I E: T = I E, then Ip = E^T T */
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c)
                T[3 * r + c] = cI[j][3 * r + 0] * E[c] + cI[j][3 * r + 1] * E[3 + c] + cI[j][3 * r + 2] * E[6 + c];
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c)
                Ip[3 * r + c] = E[r] * T[c] + E[3 + r] * T[3 + c] + E[6 + r] * T[6 + c];
        if (rx != 0.0) {
            /* - m [r]x^2 - [r]x[h']x - [h']x[r]x with r = (rx, 0, 0) */
            Ip[4] += m * rx * rx;
            Ip[8] += m * rx * rx;
            /* [r]x[h]x + [h]x[r]x = r h^T + h r^T - 2 (r.h) 1 */
            /* (0,0): 2 rx h0 - 2 rx h0 = 0 */
            Ip[4] += 2.0 * rx * hp[0];
            Ip[8] += 2.0 * rx * hp[0];
            Ip[1] -= rx * hp[1]; Ip[3] -= rx * hp[1];
            Ip[2] -= rx * hp[2]; Ip[6] -= rx * hp[2];
            hp[0] += m * rx;
        }
        cm[j - 1] += m;
        for (int e = 0; e < 3; ++e) ch_[j - 1][e] += hp[e];
        for (int e = 0; e < 9; ++e) cI[j - 1][e] += Ip[e];
    }
    for (int j = 0; j < ND; ++j) {
        const int ax = (j % 2 == 0) ? 1 : 2;
        /* F = Ic_j S_j = (I e_ax, -h x e_ax) */
        double F[6], e[3] = {0, 0, 0}, o[3];
        e[ax] = 1.0;
        F[0] = cI[j][0 + ax]; F[1] = cI[j][3 + ax]; F[2] = cI[j][6 + ax];
        cd_cross(ch_[j], e, o);
        F[3] = -o[0]; F[4] = -o[1]; F[5] = -o[2];
        M[j * ND + j] = F[ax];
        for (int i = j - 1; i >= 0; --i) {
            double G[6];
            cd_xforce_t(ch->E[i + 1], ch->rx[i + 1], F, G);
            for (int k = 0; k < 6; ++k) F[k] = G[k];
            const int axi = (i % 2 == 0) ? 1 : 2;
            M[i * ND + j] = M[j * ND + i] = F[axi];
        }
    }
}

/* qdd = M^-1 (tau - bias - F_v qd); tau holds the applied (joint or cable) torques.
   Returns 0 on success, 1 if M is not positive definite (pivot index in *bad). */
static int cd_forward_dynamics(const double *p, const double *q, const double *qd, const double *tau,
                               double *qdd, int *bad)
{
    cd_chain_t ch;
    double M[ND * ND], b[ND];
    cd_chain(p, q, &ch);
    cd_bias(p, &ch, qd, b);
    cd_mass_matrix(p, &ch, M);
    for (int j = 0; j < ND; ++j) b[j] = tau[j] - b[j] - P_joint_viscous * qd[j];
    /* Cholesky M = L L^T in place (lower triangle) */
    for (int j = 0; j < ND; ++j) {
        double s = M[j * ND + j];
        for (int k = 0; k < j; ++k) s -= M[j * ND + k] * M[j * ND + k];
        if (!(s > 0.0)) { *bad = j; return 1; }
        const double d = sqrt(s);
        M[j * ND + j] = d;
        for (int i = j + 1; i < ND; ++i) {
            double t = M[i * ND + j];
            for (int k = 0; k < j; ++k) t -= M[i * ND + k] * M[j * ND + k];
            M[i * ND + j] = t / d;
        }
    }
    for (int i = 0; i < ND; ++i) { /* L y = b */
        double s = b[i];
        for (int k = 0; k < i; ++k) s -= M[i * ND + k] * qdd[k];
        qdd[i] = s / M[i * ND + i];
    }
    for (int i = ND - 1; i >= 0; --i) { /* L^T x = y */
        double s = qdd[i];
        for (int k = i + 1; k < ND; ++k) s -= M[k * ND + i] * qdd[k];
        qdd[i] = s / M[i * ND + i];
    }
    return 0;
}

/* tip position in the base frame: joint centres advance by ell along each link's x axis */
static void cd_tip_position(const double *p, const double *q, double tip[3])
{
    double Rc[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, pos[3] = {0, 0, 0};
    for (int i = 0; i < NJ; ++i) {
        double R[9], Ra[9], Rb[9], T[9];
        cd_ujoint(q[2 * i], q[2 * i + 1], R, Ra, Rb);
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

#ifdef P_axial_stiffness
/* elastic unilateral cable: free length lam, stretch delta = L - lam, t = max(0, K delta + D ddelta)
   while taut (delta > 0), 0 when slack; K = EA / lam, D = damping_time K */
static double cd_elastic_tension(const double *p, double L, double Ld, double lam, double lamd)
{
    const double delta = L - lam;
    if (!(delta > 0.0)) return 0.0;
    const double K = P_axial_stiffness / lam;
    const double t = K * delta + P_damping_time * K * (Ld - lamd);
    return t > 0.0 ? t : 0.0;
}
#endif /* P_axial_stiffness */
#endif /* P_link_pitch */
"""


def helpers_c(n_joints: int) -> str:
    """The physics helpers for a CDRM with ``n_joints`` universal joints."""
    return HELPERS_C.replace("@NJ@", str(int(n_joints)))
