/* pose.c - per-call bone tables: validated matrices expanded for LBS, dual quaternions (and Blender's scale split)
 * for DQS. Runs once a call on the calling thread; cost is per bone, not per vertex. */
#include "internal.h"

#include <math.h>

int32_t skl_validate_matrices(const float *m, size_t n_bones)
{
    for (size_t i = 0; i < 12 * n_bones; i++) {
        float x = m[i];
        if (!(fabsf(x) <= SKL_MAX_ABS_VALUE)) return isfinite(x) ? SKL_ERR_OUT_OF_RANGE : SKL_ERR_NOT_FINITE;
    }
    return SKL_OK;
}

static void identity_cols(float *o)
{
    for (int k = 0; k < 16; k++) o[k] = 0.0f;
    o[0] = o[5] = o[10] = 1.0f;
}

void skl_pose_lbs(float *mats, const float *m, size_t n_bones)
{
    for (size_t i = 0; i < n_bones; i++) {
        const float *s = m + 12 * i;
        float *o = mats + SKL_MAT_FLOATS * i;
        for (int col = 0; col < 4; col++) {
            o[4 * col + 0] = s[col];
            o[4 * col + 1] = s[4 + col];
            o[4 * col + 2] = s[8 + col];
            o[4 * col + 3] = 0.0f;
        }
    }
    identity_cols(mats + SKL_MAT_FLOATS * n_bones); /* vertices at rest */
}

/* ---- small double-precision helpers (3x4 affine matrices are row-major: m[4*row + col]) ---- */

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void cross3(double *o, const double *a, const double *b)
{
    double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2], z = a[0] * b[1] - a[1] * b[0];
    o[0] = x;
    o[1] = y;
    o[2] = z;
}

/* Normalises in place; returns 0 (vector untouched) if it is too short to have a direction. */
static int normalize3(double *v)
{
    double l = sqrt(dot3(v, v));
    if (!(l > 1e-30)) return 0;
    v[0] /= l;
    v[1] /= l;
    v[2] /= l;
    return 1;
}

static void column(double *o, const double *m, int col)
{
    o[0] = m[col];
    o[1] = m[4 + col];
    o[2] = m[8 + col];
}

static void mul_affine(double *o, const double *a, const double *b)
{
    double r[12];
    for (int row = 0; row < 3; row++) {
        for (int col = 0; col < 4; col++) {
            double s = a[4 * row] * b[col] + a[4 * row + 1] * b[4 + col] + a[4 * row + 2] * b[8 + col];
            r[4 * row + col] = col == 3 ? s + a[4 * row + 3] : s;
        }
    }
    for (int k = 0; k < 12; k++) o[k] = r[k];
}

static double det3(const double *m)
{
    return m[0] * (m[5] * m[10] - m[6] * m[9]) - m[1] * (m[4] * m[10] - m[6] * m[8]) +
           m[2] * (m[4] * m[9] - m[5] * m[8]);
}

/* Unit quaternion (w x y z) of a 3x3 rotation given row-major with stride 4 (Shepperd's method: the largest of
 * the four candidates is >= 1, so no division by a small number whatever the input). */
static void quat_from_rot(double q[4], const double *r)
{
    double r00 = r[0], r01 = r[1], r02 = r[2], r10 = r[4], r11 = r[5], r12 = r[6], r20 = r[8], r21 = r[9],
           r22 = r[10];
    double tr = r00 + r11 + r22, s;
    if (tr > 0.0) {
        s = 2.0 * sqrt(tr + 1.0);
        q[0] = 0.25 * s;
        q[1] = (r21 - r12) / s;
        q[2] = (r02 - r20) / s;
        q[3] = (r10 - r01) / s;
    } else if (r00 >= r11 && r00 >= r22) {
        s = 2.0 * sqrt(1.0 + r00 - r11 - r22);
        q[0] = (r21 - r12) / s;
        q[1] = 0.25 * s;
        q[2] = (r01 + r10) / s;
        q[3] = (r02 + r20) / s;
    } else if (r11 >= r22) {
        s = 2.0 * sqrt(1.0 + r11 - r00 - r22);
        q[0] = (r02 - r20) / s;
        q[1] = (r01 + r10) / s;
        q[2] = 0.25 * s;
        q[3] = (r12 + r21) / s;
    } else {
        s = 2.0 * sqrt(1.0 + r22 - r00 - r11);
        q[0] = (r10 - r01) / s;
        q[1] = (r02 + r20) / s;
        q[2] = (r12 + r21) / s;
        q[3] = 0.25 * s;
    }
    double l = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int k = 0; k < 4; k++) q[k] /= l;
}

/* Quaternion of a matrix whose columns are first normalised (what Blender's mat4_to_quat does). */
static void quat_from_matrix(double q[4], const double *m)
{
    double r[12] = {0};
    for (int col = 0; col < 3; col++) {
        double c[3];
        column(c, m, col);
        normalize3(c); /* a zero column stays zero; quat_from_rot copes */
        r[col] = c[0];
        r[4 + col] = c[1];
        r[8 + col] = c[2];
    }
    quat_from_rot(q, r);
}

static void rot_from_quat(double *r, const double q[4])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    r[0] = 1 - 2 * (y * y + z * z);
    r[1] = 2 * (x * y - w * z);
    r[2] = 2 * (x * z + w * y);
    r[4] = 2 * (x * y + w * z);
    r[5] = 1 - 2 * (x * x + z * z);
    r[6] = 2 * (y * z - w * x);
    r[8] = 2 * (x * z - w * y);
    r[9] = 2 * (y * z + w * x);
    r[10] = 1 - 2 * (x * x + y * y);
    r[3] = r[7] = r[11] = 0.0;
}

/* Blender's orthogonalize_m4(m, 1): keep the Y axis, rebuild X and Z around it; here unit columns only (the scale
 * would be dropped by the quaternion conversion anyway). Degenerate axes fall back to any perpendicular. */
static void orthonormal_y(double *out, const double *m)
{
    double c0[3], c1[3], c2[3], x[3], y[3], z[3];
    column(c0, m, 0);
    column(c1, m, 1);
    column(c2, m, 2);
    y[0] = c1[0];
    y[1] = c1[1];
    y[2] = c1[2];
    if (!normalize3(y)) {
        y[0] = 0.0;
        y[1] = 1.0;
        y[2] = 0.0;
    }
    int ok = 0;
    if (dot3(y, c0) < 1.0) {
        cross3(z, c0, y);
        if (normalize3(z)) {
            cross3(x, y, z);
            ok = 1;
        }
    } else if (dot3(c0, c2) < 1.0) {
        cross3(x, y, c2);
        if (normalize3(x)) {
            cross3(z, x, y);
            ok = 1;
        }
    }
    if (!ok) {
        double v[3] = {y[1], y[2], y[0]};
        cross3(x, y, v);
        if (!normalize3(x)) { /* y = +-(1,1,1)/sqrt(3): v equals y */
            double e[3] = {1.0, 0.0, 0.0};
            cross3(x, y, e);
            normalize3(x);
        }
        cross3(z, x, y);
    }
    for (int row = 0; row < 3; row++) {
        out[4 * row + 0] = x[row];
        out[4 * row + 1] = y[row];
        out[4 * row + 2] = z[row];
        out[4 * row + 3] = 0.0;
    }
}

/* Blender's is_orthonormal_m3 on the columns (tolerance 1e-5, as in current Blender's math_matrix_c.cc). */
static int is_orthonormal(const double *m)
{
    double c[3][3];
    for (int k = 0; k < 3; k++) column(c[k], m, k);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < i; j++)
            if (fabs(dot3(c[i], c[j])) > 1e-5) return 0;
    }
    for (int i = 0; i < 3; i++)
        if (fabs(dot3(c[i], c[i]) - 1.0) > 1e-5) return 0;
    return 1;
}

/* dual = 0.5 * (0, t) * q */
static void dual_from(double d[4], const double q[4], const double t[3])
{
    d[0] = -0.5 * (t[0] * q[1] + t[1] * q[2] + t[2] * q[3]);
    d[1] = 0.5 * (t[0] * q[0] + t[1] * q[3] - t[2] * q[2]);
    d[2] = 0.5 * (-t[0] * q[3] + t[1] * q[0] + t[2] * q[1]);
    d[3] = 0.5 * (t[0] * q[2] - t[1] * q[1] + t[2] * q[0]);
}

static void store_cols(float *o, const double *m)
{
    for (int col = 0; col < 4; col++) {
        o[4 * col + 0] = (float)m[col];
        o[4 * col + 1] = (float)m[4 + col];
        o[4 * col + 2] = (float)m[8 + col];
        o[4 * col + 3] = 0.0f;
    }
}

int32_t skl_pose_dqs(float *dqs, float *scales, int *any_scaled, const float *m, const struct skl_bind *bind)
{
    size_t n_bones = bind->n_bones;
    int scaled_any = 0;
    for (size_t i = 0; i < n_bones; i++) {
        double M[12], q[4], d[4], SC[12], t[3];
        for (size_t k = 0; k < 12; k++) M[k] = m[12 * i + k];
        const double *B = bind->rest ? bind->rest + 12 * i : NULL;
        const double *Bi = bind->rest_inv ? bind->rest_inv + 12 * i : NULL;
        double P[12];
        if (B) mul_affine(P, M, B);
        else
            for (int k = 0; k < 12; k++) P[k] = M[k];
        double ds = 0.0;
        for (int col = 0; col < 3; col++) {
            double c[3];
            column(c, P, col);
            double e = sqrt(dot3(c, c)) - 1.0;
            ds += e * e;
        }
        int scaled = !is_orthonormal(M) || det3(M) < 0.0 || ds > 1e-8;
        if (!scaled) {
            /* rigid: M itself */
            quat_from_matrix(q, M);
            t[0] = M[3];
            t[1] = M[7];
            t[2] = M[11];
            for (int k = 0; k < 12; k++) SC[k] = (k == 0 || k == 5 || k == 10) ? 1.0 : 0.0;
        } else {
            /* Blender's mat4_to_dquat: P = M B; rotation from P orthogonalised around Y; baseR = that rotation
             * with P's translation; rigid part R = baseR inv(B); scale S = inv(baseR) P; SC = B S inv(B). */
            double O[12], Q[12], S[12], R[12], QT[12];
            orthonormal_y(O, P);
            double qb[4];
            quat_from_rot(qb, O);
            rot_from_quat(Q, qb);
            for (int row = 0; row < 3; row++)
                for (int col = 0; col < 3; col++) QT[4 * row + col] = Q[4 * col + row];
            QT[3] = QT[7] = QT[11] = 0.0;
            mul_affine(S, QT, P); /* translation: Q^T P_t, then minus Q^T P_t from inv(baseR): zero */
            S[3] = S[7] = S[11] = 0.0;
            double baseR[12];
            for (int k = 0; k < 12; k++) baseR[k] = Q[k];
            baseR[3] = P[3];
            baseR[7] = P[7];
            baseR[11] = P[11];
            if (B) {
                double BS[12];
                mul_affine(R, baseR, Bi);
                mul_affine(BS, B, S);
                mul_affine(SC, BS, Bi);
            } else {
                for (int k = 0; k < 12; k++) {
                    R[k] = baseR[k];
                    SC[k] = S[k];
                }
            }
            quat_from_matrix(q, R);
            t[0] = R[3];
            t[1] = R[7];
            t[2] = R[11];
            for (int k = 0; k < 12; k++)
                if (!(fabs(SC[k]) <= SKL_MAX_SCALE_VALUE)) return SKL_ERR_OUT_OF_RANGE;
            scaled_any = 1;
        }
        dual_from(d, q, t);
        for (int k = 0; k < 4; k++)
            if (!(fabs(d[k]) <= SKL_MAX_DUAL_VALUE)) return SKL_ERR_OUT_OF_RANGE;
        float *o = dqs + SKL_DQ_FLOATS * i;
        for (int k = 0; k < 4; k++) {
            o[k] = (float)q[k];
            o[4 + k] = (float)d[k];
        }
        store_cols(scales + SKL_MAT_FLOATS * i, SC);
    }
    float *o = dqs + SKL_DQ_FLOATS * n_bones; /* identity for vertices at rest */
    for (int k = 0; k < 8; k++) o[k] = k == 0 ? 1.0f : 0.0f;
    identity_cols(scales + SKL_MAT_FLOATS * n_bones);
    *any_scaled = scaled_any;
    return SKL_OK;
}

void skl_pose_pairs(float *pair_dqs, const float *dqs, const struct skl_bind *bind)
{
    for (size_t p = 0; p < bind->n_pairs; p++) {
        const float *q0 = dqs + SKL_DQ_FLOATS * bind->pair_bones[2 * p];
        const float *D = dqs + SKL_DQ_FLOATS * bind->pair_bones[2 * p + 1];
        /* the same dot, summed in the same order, as the kernels that sign per influence */
        const float d = (D[0] * q0[0] + D[2] * q0[2]) + (D[1] * q0[1] + D[3] * q0[3]);
        const float s = d < 0.0f ? -1.0f : 1.0f;
        float *o = pair_dqs + SKL_DQ_FLOATS * p;
        for (int e = 0; e < 8; e++) o[e] = s * D[e];
    }
}

/* One row of the scaled-DQS tables (SKL_PAIR_SCALED_FLOATS): bone D's dual quaternion and scale matrix C, signed by
 * s (see internal.h). */
static void scaled_row(float *o, const float *D, const float *C, double s)
{
    const double qw = D[0], qx = D[1], qy = D[2], qz = D[3];
    for (int e = 0; e < 4; e++) o[e] = (float)(s * D[e]);
    /* T = SC - I by columns (col 3: SC's translation); 0.5 q (0, T[p;1]) is linear in [p;1]. */
    for (int col = 0; col < 4; col++) {
        const double tx = C[4 * col] - (col == 0), ty = C[4 * col + 1] - (col == 1), tz = C[4 * col + 2] - (col == 2);
        double g[4] = {-0.5 * (qx * tx + qy * ty + qz * tz), 0.5 * (qw * tx + qy * tz - qz * ty),
                       0.5 * (qw * ty + qz * tx - qx * tz), 0.5 * (qw * tz + qx * ty - qy * tx)};
        if (col == 3)
            for (int e = 0; e < 4; e++) g[e] += D[4 + e];
        for (int e = 0; e < 4; e++) o[4 + 4 * col + e] = (float)(s * g[e]);
    }
    for (int col = 0; col < 3; col++)
        for (int e = 0; e < 4; e++) o[20 + 4 * col + e] = e < 3 ? C[4 * col + e] : 0.0f;
}

void skl_pose_pairs_scaled(float *pair_tab, const float *dqs, const float *scales, const struct skl_bind *bind)
{
    for (size_t p = 0; p < bind->n_pairs; p++) {
        const float *q0 = dqs + SKL_DQ_FLOATS * bind->pair_bones[2 * p];
        const size_t bj = bind->pair_bones[2 * p + 1];
        const float *D = dqs + SKL_DQ_FLOATS * bj, *C = scales + SKL_MAT_FLOATS * bj;
        const float d = (D[0] * q0[0] + D[2] * q0[2]) + (D[1] * q0[1] + D[3] * q0[3]);
        scaled_row(pair_tab + SKL_PAIR_SCALED_FLOATS * p, D, C, d < 0.0f ? -1.0 : 1.0);
    }
}

void skl_pose_bones_scaled(float *tab, const float *dqs, const float *scales, size_t n_bones)
{
    for (size_t i = 0; i <= n_bones; i++)
        scaled_row(tab + SKL_PAIR_SCALED_FLOATS * i, dqs + SKL_DQ_FLOATS * i, scales + SKL_MAT_FLOATS * i, 1.0);
}

/* The pair's sign: the slot bone's rotation against the strongest bone's, the dot in the other kernels' order. */
float skl_pair_sign(const float *dqs, const struct skl_bind *bind, size_t p)
{
    const float *q0 = dqs + SKL_DQ_FLOATS * bind->pair_bones[2 * p];
    const float *D = dqs + SKL_DQ_FLOATS * bind->pair_bones[2 * p + 1];
    const float d = (D[0] * q0[0] + D[2] * q0[2]) + (D[1] * q0[1] + D[3] * q0[3]);
    return d < 0.0f ? -1.0f : 1.0f;
}
