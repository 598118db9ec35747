"""C source of the generic CDPR plant physics (pasted into every CDPR platform FMU as
``helpers_c``; ``docs/families/cdpr.md``, "Plant").

The plant's own implementation, written from the forces at the attachment points
(Newton–Euler of a rigid body), independent of the controller side:

* state: the centre of mass r_c and its velocity v_c (world); planar: the angle φ and φ̇;
  6-DOF: a quaternion q = (w, x, y, z) (platform → world, normalised wherever it is read:
  R = R(q/|q|)) and the angular velocity ω_b in the platform frame;
* P = r_c − R r_g; attachment B_i = P + ρ_i, ρ_i = R b_i, Ḃ_i = v_c + ω × (B_i − r_c);
* cable i's straight segment runs from E_i to B_i: E_i = D_i for an eyelet, the pulley's
  tangent point T_i for a swivelling pulley (:func:`cd_pulley`, the geometry of
  :func:`plant_models.families.cdpr.parameters.pulley_exit`); L_i = |B_i − E_i| (+ r_i β_i),
  u_i = (B_i − E_i)/|B_i − E_i|, L̇_i = u_i · Ḃ_i (the tangent point's motion changes the
  length only to second order);
* the force of cable i, f_i = −t_i u_i, acts at B_i: F = Σ f_i, M_P = Σ ρ_i × f_i;
* m v̇_c = F + d + m g (g the gravity vector, d a disturbance at the centre of mass), the
  moment about the centre of mass M_c = M_P − (R r_g) × F; planar: I_zz φ̈ = M_c,z;
  6-DOF: q̇ = ½ q ⊗ (0, ω_b), I ω̇_b = Rᵀ M_c − ω_b × I ω_b (I the tensor about the centre of
  mass, platform axes).

Geometry parameters: ``exits``, ``attachments`` and ``pulley_axes`` are 3 values per cable
(x, y, z; z = 0 for a planar robot), ``pulley_radii`` one (0: an eyelet); cable i is wound
by drive ``cd_drive[i]``. Indices are 0-based here (cable i is the FMU's ``[i + 1]``).
"""

from __future__ import annotations

from plant_models.cable.catenary import CATENARY_C
from plant_models.cable.fmu_parts import CABLE_C

from .parameters import COINCIDENT, SMALL_ANGLE, CdprParameters

HELPERS_C = r"""
#define NC @NC@ /* cables */
#define NDRV @NDRV@ /* drives */
#define CD_PLANAR @PLANAR@ /* 1: x, y, phi in the x-y plane; 0: 6-DOF */
#define CD_COINCIDENT @COINCIDENT@
#define CD_TWO_PI 6.283185307179586
/* the drive that winds cable i */
static const int cd_drive[NC] = @DRIVE@;

static int cd_all_finite(const double *v, int n)
{
    for (int i = 0; i < n; ++i) if (!isfinite(v[i])) return 0;
    return 1;
}

typedef struct {
    double R[3][3];  /* platform -> world */
    double q[4];     /* normalised quaternion (w, x, y, z) (6-DOF only) */
    double ww[3];    /* angular velocity, world (rad/s) */
    double c[3];     /* R r_g: from P to the centre of mass, world (m) */
    double P[3];     /* the reference point P (m) */
    double vP[3];    /* its velocity (m/s) */
    double L[NC];    /* cable lengths from D_i, the pulley's wrap included (m) */
    double Ld[NC];   /* dL_i/dt (m/s) */
    double t[NC];    /* applied tensions (N) */
    double F[3];     /* sum of the cable forces (N, world) */
    double M[3];     /* their moment about P (N.m, world) */
} cd_state_t;

/* the platform's frame from the centre of mass rc, its velocity vc and the attitude: the
   normalised quaternion quat (6-DOF) or the angle phi = quat[0] (planar) with the angular
   velocity w (platform frame; planar: w[0] = phidot). 1 if the quaternion is degenerate. */
static int cd_frame(const double *p, const double *rc, const double *vc, const double *quat, const double *w,
                    cd_state_t *s)
{
    double wb[3];
#if CD_PLANAR
    const double cp = cos(quat[0]), sp = sin(quat[0]);
    (void)p;
    s->R[0][0] = cp; s->R[0][1] = -sp; s->R[0][2] = 0.0;
    s->R[1][0] = sp; s->R[1][1] = cp; s->R[1][2] = 0.0;
    s->R[2][0] = 0.0; s->R[2][1] = 0.0; s->R[2][2] = 1.0;
    wb[0] = 0.0; wb[1] = 0.0; wb[2] = w[0];
#else
    const double n2 = quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3];
    if (!(n2 > 1e-12)) return 1;
    const double inv = 1.0 / sqrt(n2);
    for (int a = 0; a < 4; ++a) s->q[a] = quat[a] * inv;
    const double qw = s->q[0], x = s->q[1], y = s->q[2], z = s->q[3];
    s->R[0][0] = 1.0 - 2.0 * (y * y + z * z); s->R[0][1] = 2.0 * (x * y - qw * z); s->R[0][2] = 2.0 * (x * z + qw * y);
    s->R[1][0] = 2.0 * (x * y + qw * z); s->R[1][1] = 1.0 - 2.0 * (x * x + z * z); s->R[1][2] = 2.0 * (y * z - qw * x);
    s->R[2][0] = 2.0 * (x * z - qw * y); s->R[2][1] = 2.0 * (y * z + qw * x); s->R[2][2] = 1.0 - 2.0 * (x * x + y * y);
    wb[0] = w[0]; wb[1] = w[1]; wb[2] = w[2];
#endif
    for (int a = 0; a < 3; ++a) {
        s->ww[a] = s->R[a][0] * wb[0] + s->R[a][1] * wb[1] + s->R[a][2] * wb[2];
        s->c[a] = s->R[a][0] * P_centre_of_mass(0) + s->R[a][1] * P_centre_of_mass(1) + s->R[a][2] * P_centre_of_mass(2);
        s->P[a] = rc[a] - s->c[a];
    }
    /* v_P = v_c + w x (P - r_c) = v_c - w x c */
    s->vP[0] = vc[0] - (s->ww[1] * s->c[2] - s->ww[2] * s->c[1]);
    s->vP[1] = vc[1] - (s->ww[2] * s->c[0] - s->ww[0] * s->c[2]);
    s->vP[2] = vc[2] - (s->ww[0] * s->c[1] - s->ww[1] * s->c[0]);
    return 0;
}

/* swivelling pulley: the cable arrives at D along the unit axis a, the pulley (radius r)
   swivels about a to hold B in its plane; the tangent point T and the wrap angle beta into
   tp and *beta; 0, or 1 if B is on the axis or inside the pulley's circle.
   In the pulley plane B is at (rho, along) from the centre, d = |(rho, along)|; the wrap angle
   is beta = A - theta with A = acos(-r/d) and theta = atan2(along, rho), so cos(beta) and
   sin(beta) follow from cos A = -r/d, sin A = sqrt(d^2 - r^2)/d, cos theta = rho/d and
   sin theta = along/d without a trigonometric call, and beta itself from one atan2 (in [0, 2 pi)). */
static int cd_pulley(const double *D, const double *a, double r, const double *B, double *tp, double *beta)
{
    const double v0 = B[0] - D[0], v1 = B[1] - D[1], v2 = B[2] - D[2];
    const double along = a[0] * v0 + a[1] * v1 + a[2] * v2;
    const double p0 = v0 - along * a[0], p1 = v1 - along * a[1], p2 = v2 - along * a[2];
    const double dist = sqrt(p0 * p0 + p1 * p1 + p2 * p2);
    if (dist < CD_COINCIDENT) return 1;
    const double e0 = p0 / dist, e1 = p1 / dist, e2 = p2 / dist;
    const double rho = dist - r, d2 = rho * rho + along * along;
    if (!(d2 > r * r)) return 1;
    const double tangent = sqrt(d2 - r * r);  /* the straight segment's length */
    const double cb = (tangent * along - r * rho) / d2, sb = (tangent * rho + r * along) / d2;
    double b = atan2(sb, cb);
    if (b < 0.0) b += CD_TWO_PI;
    const double cc = r * (1.0 - cb), ss = r * sb;
    tp[0] = D[0] + cc * e0 + ss * a[0]; tp[1] = D[1] + cc * e1 + ss * a[1]; tp[2] = D[2] + cc * e2 + ss * a[2];
    *beta = b;
    return 0;
}

/* One pass over the cables (cd_frame done): lengths, their rates, tensions, the cable force
   and its moment about P. Tensions: tin[i] (already >= 0) when lam is NULL, else the elastic
   cable of free length lam[i] paid out at lamd[i]. Returns 0, or the 1-based index of a cable
   of zero length or with no tangent on its pulley. */
static int cd_cables(const double *p, const double *tin, const double *lam, const double *lamd, cd_state_t *s)
{
    double F0 = 0.0, F1 = 0.0, F2 = 0.0, M0 = 0.0, M1 = 0.0, M2 = 0.0;
    (void)lam; (void)lamd;
    for (int i = 0; i < NC; ++i) {
        const double bx = P_attachments(3 * i), by = P_attachments(3 * i + 1), bz = P_attachments(3 * i + 2);
        const double r0 = s->R[0][0] * bx + s->R[0][1] * by + s->R[0][2] * bz;
        const double r1 = s->R[1][0] * bx + s->R[1][1] * by + s->R[1][2] * bz;
        const double r2 = s->R[2][0] * bx + s->R[2][1] * by + s->R[2][2] * bz;
        const double B[3] = {s->P[0] + r0, s->P[1] + r1, s->P[2] + r2};
        double E[3] = {P_exits(3 * i), P_exits(3 * i + 1), P_exits(3 * i + 2)}, wrap = 0.0;
        const double radius = P_pulley_radii(i);
        if (radius > 0.0) {
            const double D[3] = {E[0], E[1], E[2]};
            double beta;
            if (cd_pulley(D, P_pulley_axes_PTR + 3 * i, radius, B, E, &beta)) return i + 1;
            wrap = radius * beta;
        }
        const double d0 = B[0] - E[0], d1 = B[1] - E[1], d2 = B[2] - E[2];
        const double l = sqrt(d0 * d0 + d1 * d1 + d2 * d2);
        if (!(l > CD_COINCIDENT)) return i + 1;
        const double il = 1.0 / l;
        const double u0 = d0 * il, u1 = d1 * il, u2 = d2 * il;
        /* dB_i/dt = v_P + w x rho */
        const double b0 = s->vP[0] + s->ww[1] * r2 - s->ww[2] * r1;
        const double b1 = s->vP[1] + s->ww[2] * r0 - s->ww[0] * r2;
        const double b2 = s->vP[2] + s->ww[0] * r1 - s->ww[1] * r0;
        const double L = l + wrap, Ld = u0 * b0 + u1 * b1 + u2 * b2;
        double t;
#ifdef P_axial_stiffness
        t = lam ? cable_elastic_tension(p, L, Ld, lam[i], lamd[i]) : tin[i];
#else
        t = tin[i];
#endif
        s->L[i] = L;
        s->Ld[i] = Ld;
        s->t[i] = t;
        const double f0 = -t * u0, f1 = -t * u1, f2 = -t * u2;
        F0 += f0; F1 += f1; F2 += f2;
        M0 += r1 * f2 - r2 * f1;
        M1 += r2 * f0 - r0 * f2;
        M2 += r0 * f1 - r1 * f0;
    }
    s->F[0] = F0; s->F[1] = F1; s->F[2] = F2;
    s->M[0] = M0; s->M[1] = M1; s->M[2] = M2;
    return 0;
}

/* Newton-Euler: derivatives of the centre of mass, its velocity, the attitude and the angular
   velocity under the cable force/moment plus an applied force fa (at the centre of mass) and
   moment ma (about P), and gravity; att is the raw attitude state (planar: phi),
   w the angular velocity state (planar: phidot; 6-DOF: body frame). */
static void cd_rigid_body(const double *p, const cd_state_t *s, const double *vc, const double *att, const double *w,
                          const double *fa, const double *ma, double *d_rc, double *d_vc, double *d_att, double *d_w)
{
    const double im = 1.0 / P_mass;
    double F[3], Mc[3];
    for (int a = 0; a < 3; ++a) { F[a] = s->F[a] + fa[a]; d_rc[a] = vc[a]; }
    /* about the centre of mass: M_c = M_P + (P - r_c) x F = M_P - c x F */
    for (int a = 0; a < 3; ++a) Mc[a] = s->M[a] + ma[a];
    Mc[0] -= s->c[1] * F[2] - s->c[2] * F[1];
    Mc[1] -= s->c[2] * F[0] - s->c[0] * F[2];
    Mc[2] -= s->c[0] * F[1] - s->c[1] * F[0];
#if CD_PLANAR
    (void)att;
    d_vc[0] = F[0] * im + P_gravity_vector(0);
    d_vc[1] = F[1] * im + P_gravity_vector(1);
    d_vc[2] = 0.0;
    d_att[0] = w[0];
    d_w[0] = Mc[2] / P_inertia_z;
#else
    for (int a = 0; a < 3; ++a) d_vc[a] = F[a] * im + P_gravity_vector(a);
    /* qdot = 1/2 q (x) (0, w_b) */
    d_att[0] = -0.5 * (att[1] * w[0] + att[2] * w[1] + att[3] * w[2]);
    d_att[1] = 0.5 * (att[0] * w[0] + att[2] * w[2] - att[3] * w[1]);
    d_att[2] = 0.5 * (att[0] * w[1] + att[3] * w[0] - att[1] * w[2]);
    d_att[3] = 0.5 * (att[0] * w[2] + att[1] * w[1] - att[2] * w[0]);
    /* I wdot_b = R^T M_c - w_b x I w_b, I = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]] */
    const double xx = P_inertia(0), yy = P_inertia(1), zz = P_inertia(2), xy = P_inertia(3), xz = P_inertia(4),
                 yz = P_inertia(5);
    double mb[3], h[3], rhs[3];
    for (int a = 0; a < 3; ++a) mb[a] = s->R[0][a] * Mc[0] + s->R[1][a] * Mc[1] + s->R[2][a] * Mc[2];
    h[0] = xx * w[0] + xy * w[1] + xz * w[2];
    h[1] = xy * w[0] + yy * w[1] + yz * w[2];
    h[2] = xz * w[0] + yz * w[1] + zz * w[2];
    rhs[0] = mb[0] - (w[1] * h[2] - w[2] * h[1]);
    rhs[1] = mb[1] - (w[2] * h[0] - w[0] * h[2]);
    rhs[2] = mb[2] - (w[0] * h[1] - w[1] * h[0]);
    /* the symmetric 3 x 3 solve by the adjugate */
    const double a00 = yy * zz - yz * yz, a01 = xz * yz - xy * zz, a02 = xy * yz - xz * yy;
    const double a11 = xx * zz - xz * xz, a12 = xy * xz - xx * yz, a22 = xx * yy - xy * xy;
    const double det = xx * a00 + xy * a01 + xz * a02;
    d_w[0] = (a00 * rhs[0] + a01 * rhs[1] + a02 * rhs[2]) / det;
    d_w[1] = (a01 * rhs[0] + a11 * rhs[1] + a12 * rhs[2]) / det;
    d_w[2] = (a02 * rhs[0] + a12 * rhs[1] + a22 * rhs[2]) / det;
#endif
}

/* rotation vector (axis * angle, |angle| <= pi) of the normalised quaternion q */
static void cd_rotation_vector(const double *q, double *rv)
{
    const double sg = q[0] < 0.0 ? -1.0 : 1.0;
    const double w = sg * q[0], x = sg * q[1], y = sg * q[2], z = sg * q[3];
    const double sn = sqrt(x * x + y * y + z * z);
    const double f = sn > 0.0 ? 2.0 * atan2(sn, w) / sn : 2.0 / w;
    rv[0] = f * x; rv[1] = f * y; rv[2] = f * z;
}

/* the quaternion of the rotation vector rv */
static void cd_quaternion(const double *rv, double *q)
{
    const double angle = sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]);
    const double f = angle > 1e-8 ? sin(0.5 * angle) / angle : 0.5 - angle * angle / 48.0;
    q[0] = cos(0.5 * angle); q[1] = f * rv[0]; q[2] = f * rv[1]; q[3] = f * rv[2];
}

/* y = T(theta)^T x (transpose = 1) or T(theta)^-T x (transpose = -1) or T^-1 x (2):
   T = I + a K + b K^2, T^-1 = I - K/2 + c K^2, K = [theta]x, a = (1 - cos)/theta^2,
   b = (theta - sin)/theta^3, c = (1 - (theta/2) cot(theta/2))/theta^2; K^T = -K */
static void cd_rotation_jacobian(const double *th, const double *x, int which, double *y)
{
    const double s = th[0] * th[0] + th[1] * th[1] + th[2] * th[2], angle = sqrt(s);
    double k1, k2;
    if (which == 1) { /* T^T = I - a K + b K^2 */
        k1 = angle < @SMALL@ ? -(0.5 - s / 24.0 + s * s / 720.0) : -(1.0 - cos(angle)) / s;
        k2 = angle < @SMALL@ ? 1.0 / 6.0 - s / 120.0 + s * s / 5040.0 : (angle - sin(angle)) / (s * angle);
    } else { /* T^-1 = I - K/2 + c K^2; T^-T = I + K/2 + c K^2 */
        k1 = which == 2 ? -0.5 : 0.5;
        k2 = angle < @SMALL@ ? 1.0 / 12.0 + s / 720.0 + s * s / 30240.0
                             : (1.0 - 0.5 * angle * cos(0.5 * angle) / sin(0.5 * angle)) / s;
    }
    /* K x = th x x, K^2 x = th x (th x x) */
    const double kx[3] = {th[1] * x[2] - th[2] * x[1], th[2] * x[0] - th[0] * x[2], th[0] * x[1] - th[1] * x[0]};
    const double kkx[3] = {th[1] * kx[2] - th[2] * kx[1], th[2] * kx[0] - th[0] * kx[2], th[0] * kx[1] - th[1] * kx[0]};
    for (int a = 0; a < 3; ++a) y[a] = x[a] + k1 * kx[a] + k2 * kkx[a];
}
"""

def helpers_c(params: CdprParameters, sag: bool = False) -> str:
    """The CDPR platform physics after the shared cable C (elastic cable, motor law); with
    ``sag`` the elastic catenary and the sag level's cable pass after it."""
    drive = params.drive_of_cable()
    planar = params.platform.motion == "planar"
    return CABLE_C + (HELPERS_C.replace("@NC@", str(params.n_cables)).replace("@NDRV@", str(len(params.drives())))
                      .replace("@PLANAR@", "1" if planar else "0").replace("@COINCIDENT@", repr(COINCIDENT))
                      .replace("@SMALL@", repr(SMALL_ANGLE))
                      .replace("@DRIVE@", "{" + ", ".join(map(str, drive)) + "}")) + (
        CATENARY_C + SAG_C if sag else "")


SAG_C = r"""
/* ---- the sag level: every cable an elastic catenary (plant_models/cable/catenary.py) ----
   Cable i of free length lam (drum to attachment, unstretched) leaves its exit E_i (the eyelet
   D_i, or the tangent point T_i of the straight chord on its pulley, whose wrap r_i beta_i
   holds the unstretched length lam_w = r_i beta_i EA / (EA + T_A) at the exit tension T_A) and
   hangs over the span of unstretched length L0 = lam - lam_w to B_i under its weight
   w = cable_mass_per_length |cable_gravity| per unstretched length. The catenary gives the
   static end forces f_B (on the platform) and f_A (on the frame); the winch level's damping
   t_d = damping_time (EA/lam) (dL/dt - dlam/dt) is added along the chord while the cable is
   stretched (L > lam, L = chord + wrap), t_d >= -min(T_A, T_B) (a cable never pushes). With
   w = 0 this is the winch level's cable exactly: T = EA (L - lam)/lam, 0 when slack.
   The platform gets f_B - t_d u (u the chord's unit vector from E_i to B_i); s->t[i] is the
   tension at the attachment |f_B| + t_d, ta[i] the drum's |f_A| + t_d. hv (2 per cable) is
   the warm start (H, V) in and the solution out. */
typedef struct {
    double ta[NC];   /* tension at the exit, seen by the drum (N) */
    double sag[NC];  /* stretched arc length of the span minus its chord (m) */
} cd_sag_t;

/* the stretched arc length minus the chord l of a span of unstretched length L0, weight w
   per length, end tension components (H, V) at B: L0 + (1/EA) int T ds - l with
   int T ds = (V T_B - (V - W) T_A + H^2 [asinh(V/H) - asinh((V - W)/H)]) / (2 w) */
static double cd_sag_length(double H, double V, double L0, double EA, double w, double l)
{
    if (!(w > 0.0)) return 0.0;
    const double W = w * L0, Vm = V - W;
    const double tb = sqrt(H * H + V * V), ta = sqrt(H * H + Vm * Vm);
    const double S = H > 0.0 ? H * H * (asinh(V / H) - asinh(Vm / H)) : 0.0;
    return L0 + (V * tb - Vm * ta + S) / (2.0 * w * EA) - l;
}

/* One pass over the cables (cd_frame done) as cd_cables with lam/lamd, the cables catenaries.
   hv: 2 NC warm starts in, solutions out; damped: add the damping term; out: the drum
   tensions and (with_sag) the sag lengths. Returns 0, the 1-based index of a cable with no
   length, or minus it for a cable whose catenary fails (its free length within its pulley's
   wrap, or no convergence: *code the catenary's error, 0 for the wrap). */
static int cd_sag_cables(const double *p, const double *lam, const double *lamd, int damped, int with_sag,
                         double *hv, cd_state_t *s, cd_sag_t *out, int *code)
{
    double F0 = 0.0, F1 = 0.0, F2 = 0.0, M0 = 0.0, M1 = 0.0, M2 = 0.0;
    const double gn = sqrt(P_cable_gravity(0) * P_cable_gravity(0) + P_cable_gravity(1) * P_cable_gravity(1)
                           + P_cable_gravity(2) * P_cable_gravity(2));
    const double w = gn > 0.0 ? P_cable_mass_per_length * gn : 0.0, EA = P_axial_stiffness;
    const double *down = gn > 0.0 ? P_cable_gravity_PTR : NULL;
    for (int i = 0; i < NC; ++i) {
        const double bx = P_attachments(3 * i), by = P_attachments(3 * i + 1), bz = P_attachments(3 * i + 2);
        const double r0 = s->R[0][0] * bx + s->R[0][1] * by + s->R[0][2] * bz;
        const double r1 = s->R[1][0] * bx + s->R[1][1] * by + s->R[1][2] * bz;
        const double r2 = s->R[2][0] * bx + s->R[2][1] * by + s->R[2][2] * bz;
        const double B[3] = {s->P[0] + r0, s->P[1] + r1, s->P[2] + r2};
        double E[3] = {P_exits(3 * i), P_exits(3 * i + 1), P_exits(3 * i + 2)}, wrap = 0.0;
        const double radius = P_pulley_radii(i);
        if (radius > 0.0) {
            const double D[3] = {E[0], E[1], E[2]};
            double beta;
            if (cd_pulley(D, P_pulley_axes_PTR + 3 * i, radius, B, E, &beta)) return i + 1;
            wrap = radius * beta;
        }
        const double d0 = B[0] - E[0], d1 = B[1] - E[1], d2 = B[2] - E[2];
        const double l = sqrt(d0 * d0 + d1 * d1 + d2 * d2);
        if (!(l > CD_COINCIDENT)) return i + 1;
        const double il = 1.0 / l;
        const double u0 = d0 * il, u1 = d1 * il, u2 = d2 * il;
        const double b0 = s->vP[0] + s->ww[1] * r2 - s->ww[2] * r1;
        const double b1 = s->vP[1] + s->ww[2] * r0 - s->ww[0] * r2;
        const double b2 = s->vP[2] + s->ww[0] * r1 - s->ww[1] * r0;
        const double L = l + wrap, Ld = u0 * b0 + u1 * b1 + u2 * b2;
        double *h = hv + 2 * i, fb[3], fa[3], L0 = lam[i] - wrap, ta;
        if (wrap > 0.0) {  /* the wrap's unstretched length at the exit tension: a fixed point, contraction ~ wrap/L0 */
            const double Vm = h[1] - w * L0;
            ta = sqrt(h[0] * h[0] + Vm * Vm);
            for (int k = 0; k < 20; ++k) {
                const double next = lam[i] - wrap * EA / (EA + ta);
                if (!(next > 0.0)) { *code = 0; return -(i + 1); }
                const int n = catenary_end_forces(E, B, down, next, EA, w, h, fb, fa);
                if (n < 0) { *code = n; return -(i + 1); }
                ta = sqrt(fa[0] * fa[0] + fa[1] * fa[1] + fa[2] * fa[2]);
                const int done = fabs(next - L0) <= 4.0 * CATENARY_EPS * lam[i];
                L0 = next;
                if (done) break;
            }
        } else {
            if (!(L0 > 0.0)) { *code = 0; return -(i + 1); }
            const int n = catenary_end_forces(E, B, down, L0, EA, w, h, fb, fa);
            if (n < 0) { *code = n; return -(i + 1); }
            ta = sqrt(fa[0] * fa[0] + fa[1] * fa[1] + fa[2] * fa[2]);
        }
        const double tb = sqrt(fb[0] * fb[0] + fb[1] * fb[1] + fb[2] * fb[2]);
        double td = 0.0;
        if (damped && L - lam[i] > 0.0) {
            td = P_damping_time * EA / lam[i] * (Ld - lamd[i]);
            const double floor = -(ta < tb ? ta : tb);
            if (td < floor) td = floor;
        }
        s->L[i] = L;
        s->Ld[i] = Ld;
        s->t[i] = tb + td;
        out->ta[i] = ta + td;
        const double f0 = fb[0] - td * u0, f1 = fb[1] - td * u1, f2 = fb[2] - td * u2;
        F0 += f0; F1 += f1; F2 += f2;
        M0 += r1 * f2 - r2 * f1;
        M1 += r2 * f0 - r0 * f2;
        M2 += r0 * f1 - r1 * f0;
        out->sag[i] = with_sag ? cd_sag_length(h[0], h[1], L0, EA, w, l) : 0.0;
    }
    s->F[0] = F0; s->F[1] = F1; s->F[2] = F2;
    s->M[0] = M0; s->M[1] = M1; s->M[2] = M2;
    return 0;
}
"""
