"""C source of the KNTU planar plant physics (pasted into every KNTU platform FMU as ``helpers_c``).

The plant's own implementation of the physics of ``docs/families/kntu.md``, written from the
forces at the attachment points (Newton–Euler of a rigid planar body), independent of the
controller side (which uses the structure matrix f = −Jᵀt):

* winch i at A_i = (s_x,i W/2, s_y,i H/2) with the signs of
  :data:`plant_models.families.kntu.parameters.WINCH_SIGNS` (substituted below);
* attachment B_i = p + r_i, r_i = R_B (cos φ_i, sin φ_i), φ_i = φ_G + θ_Bi; cable i is the
  straight segment A_i B_i of length L_i = |A_i − B_i|, unit vector u_i = (A_i − B_i)/L_i;
* velocity of B_i: v + ω ẑ × r_i = (v_x − ω r_y, v_y + ω r_x); L̇_i = −u_i · Ḃ_i;
* the force of cable i on the body F_i = t_i u_i (towards its winch) acts at B_i:
  m ẍ = Σ F_x, m ÿ = Σ F_y − m g, I_z φ̈ = Σ (r_i × F_i)_z = Σ (r_x F_y − r_y F_x).

Indices are 0-based here (cable i = 0..3 is the FMU's ``[i + 1]``).
"""

from __future__ import annotations

from plant_models.cable.fmu_parts import CABLE_C

from .parameters import WINCH_SIGNS

#: a cable shorter than this (m) counts as of zero length: its direction is undefined
ZERO_LENGTH = 1e-9

HELPERS_C = r"""
#define NC 4 /* cables */
#define ND 3 /* pose coordinates x_G, y_G, phi_G */
#define KN_ZERO_LENGTH @ZERO@
/* signs of winch i's vertex: A_i = (sx W/2, sy H/2) */
static const double kn_sx[NC] = @SX@;
static const double kn_sy[NC] = @SY@;

static int kn_all_finite(const double *v, int n)
{
    for (int i = 0; i < n; ++i) if (!isfinite(v[i])) return 0;
    return 1;
}

typedef struct {
    double L[NC];     /* |A_i - B_i| (m) */
    double Ld[NC];    /* dL_i/dt (m/s) */
    double u[NC][2];  /* unit vector from B_i towards A_i */
    double r[NC][2];  /* B_i - p (m), in the frame */
} kn_cables_t;

/* cable geometry at pose (x, y, phi) and velocity (vx, vy, omega); returns 0, or the 1-based
   index of the first cable of zero length */
static int kn_cables(const double *p, const double *pose, const double *vel, kn_cables_t *cg)
{
    const double hw = 0.5 * P_frame_width, hh = 0.5 * P_frame_height;
    for (int i = 0; i < NC; ++i) {
        const double th = pose[2] + P_attachment_angles(i);
        const double rx = P_attachment_radius * cos(th), ry = P_attachment_radius * sin(th);
        const double dx = kn_sx[i] * hw - (pose[0] + rx), dy = kn_sy[i] * hh - (pose[1] + ry);
        const double L = sqrt(dx * dx + dy * dy);
        if (!(L > KN_ZERO_LENGTH)) return i + 1;
        const double ux = dx / L, uy = dy / L;
        const double bx = vel[0] - vel[2] * ry, by = vel[1] + vel[2] * rx; /* dB_i/dt */
        cg->L[i] = L;
        cg->Ld[i] = -(ux * bx + uy * by);
        cg->u[i][0] = ux; cg->u[i][1] = uy;
        cg->r[i][0] = rx; cg->r[i][1] = ry;
    }
    return 0;
}

/* wrench (F_x, F_y, M_z about the centre) of the tensions t, each pulling B_i towards A_i */
static void kn_cable_wrench(const kn_cables_t *cg, const double *t, double *w)
{
    w[0] = w[1] = w[2] = 0.0;
    for (int i = 0; i < NC; ++i) {
        const double fx = t[i] * cg->u[i][0], fy = t[i] * cg->u[i][1];
        w[0] += fx;
        w[1] += fy;
        w[2] += cg->r[i][0] * fy - cg->r[i][1] * fx;
    }
}

/* Newton-Euler of the planar body under the wrench w (about its centre) and gravity along -y */
static void kn_acceleration(const double *p, const double *w, double *acc)
{
    acc[0] = w[0] / P_mass;
    acc[1] = w[1] / P_mass - P_gravity;
    acc[2] = w[2] / P_inertia_z;
}
"""


def helpers_c() -> str:
    """The KNTU platform physics and the shared cable C (elastic cable, motor law)."""
    sx = "{" + ", ".join(repr(float(s)) for s, _ in WINCH_SIGNS) + "}"
    sy = "{" + ", ".join(repr(float(s)) for _, s in WINCH_SIGNS) + "}"
    return (HELPERS_C.replace("@SX@", sx).replace("@SY@", sy).replace("@ZERO@", repr(ZERO_LENGTH))) + CABLE_C
