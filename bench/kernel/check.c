/* check.c - double-precision LBS and DQS for a sample of vertices, so a fast but wrong kernel is caught. */
#include "bench.h"

#include <math.h>

#include "skinlab.h"

typedef struct dq {
    double r[4], d[4]; /* real and dual parts, (w, x, y, z) */
} dq;

static void quat_mul(const double a[4], const double b[4], double out[4])
{
    out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

/* Rotation part of a rigid 3x4 matrix to a unit quaternion (Shepperd's method: pivot on the largest term). */
static void matrix_to_quat(const float *m, double q[4])
{
    double m00 = m[0], m01 = m[1], m02 = m[2], m10 = m[4], m11 = m[5], m12 = m[6], m20 = m[8], m21 = m[9],
           m22 = m[10];
    double tr = m00 + m11 + m22;
    if (tr > 0) {
        double s = 2.0 * sqrt(1.0 + tr);
        q[0] = 0.25 * s, q[1] = (m21 - m12) / s, q[2] = (m02 - m20) / s, q[3] = (m10 - m01) / s;
    } else if (m00 > m11 && m00 > m22) {
        double s = 2.0 * sqrt(1.0 + m00 - m11 - m22);
        q[0] = (m21 - m12) / s, q[1] = 0.25 * s, q[2] = (m01 + m10) / s, q[3] = (m02 + m20) / s;
    } else if (m11 > m22) {
        double s = 2.0 * sqrt(1.0 + m11 - m00 - m22);
        q[0] = (m02 - m20) / s, q[1] = (m01 + m10) / s, q[2] = 0.25 * s, q[3] = (m12 + m21) / s;
    } else {
        double s = 2.0 * sqrt(1.0 + m22 - m00 - m11);
        q[0] = (m10 - m01) / s, q[1] = (m02 + m20) / s, q[2] = (m12 + m21) / s, q[3] = 0.25 * s;
    }
    double len = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int k = 0; k < 4; k++)
        q[k] /= len;
}

static dq matrix_to_dq(const float *m)
{
    dq out;
    matrix_to_quat(m, out.r);
    double t[4] = {0, m[3], m[7], m[11]};
    quat_mul(t, out.r, out.d); /* d = t q / 2 */
    for (int k = 0; k < 4; k++)
        out.d[k] *= 0.5;
    return out;
}

static double qdot(const double a[4], const double b[4])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
}

/* v' = q v q* for a unit q. */
static void quat_rotate(const double q[4], const double v[3], double out[3])
{
    double p[4] = {0, v[0], v[1], v[2]}, t[4], c[4] = {q[0], -q[1], -q[2], -q[3]}, r[4];
    quat_mul(q, p, t);
    quat_mul(t, c, r);
    out[0] = r[1], out[1] = r[2], out[2] = r[3];
}

static void unit3(double v[3])
{
    double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (len > 0)
        v[0] /= len, v[1] /= len, v[2] /= len;
}

static double err3(const double ref[3], const float *got)
{
    double e = 0;
    for (int k = 0; k < 3; k++) {
        double d = fabs(ref[k] - (double)got[k]);
        e = d > e ? d : e;
    }
    return e;
}

bench_check bench_check_deform(const bench_mesh *m, int method, const float *matrices, const float *positions,
                               const float *normals, size_t n_samples)
{
    bench_check out = {0, 0.0, 0.0};
    size_t step = m->n_vertices / n_samples ? m->n_vertices / n_samples : 1;
    for (size_t i = 0; i < m->n_vertices; i += step) {
        uint32_t b0 = m->offsets[i], b1 = m->offsets[i + 1];
        double total = 0, p[3], n[3], rp[3] = {0, 0, 0}, rn[3] = {0, 0, 0};
        for (int k = 0; k < 3; k++)
            p[k] = (double)m->positions[3 * i + (size_t)k], n[k] = (double)m->normals[3 * i + (size_t)k];
        for (uint32_t j = b0; j < b1; j++)
            total += (double)m->weights[j];
        if (total <= (double)SKL_MIN_WEIGHT_SUM) {
            rp[0] = p[0], rp[1] = p[1], rp[2] = p[2];
            rn[0] = n[0], rn[1] = n[1], rn[2] = n[2];
        } else if (method == SKL_METHOD_LBS) {
            double a[12] = {0};
            for (uint32_t j = b0; j < b1; j++) {
                const float *mx = matrices + 12 * (size_t)m->bones[j];
                double w = (double)m->weights[j] / total;
                for (int k = 0; k < 12; k++)
                    a[k] += w * (double)mx[k];
            }
            for (int r = 0; r < 3; r++)
                rp[r] = a[4 * r] * p[0] + a[4 * r + 1] * p[1] + a[4 * r + 2] * p[2] + a[4 * r + 3];
            /* cofactor of the blended 3x3: its columns are c1 x c2, c2 x c0, c0 x c1 */
            double c[3][3], cof[3][3];
            for (int col = 0; col < 3; col++)
                for (int r = 0; r < 3; r++)
                    c[col][r] = a[4 * r + col];
            for (int col = 0; col < 3; col++) {
                const double *x = c[(col + 1) % 3], *y = c[(col + 2) % 3];
                cof[col][0] = x[1] * y[2] - x[2] * y[1];
                cof[col][1] = x[2] * y[0] - x[0] * y[2];
                cof[col][2] = x[0] * y[1] - x[1] * y[0];
            }
            for (int r = 0; r < 3; r++)
                rn[r] = cof[0][r] * n[0] + cof[1][r] * n[1] + cof[2][r] * n[2];
            unit3(rn);
        } else {
            /* Hemisphere: align every quaternion to the heaviest influence's; skip the vertex if any aligned pair is
             * not clearly on one side, since conventions (running sum, heaviest, first) may then differ. */
            uint32_t heavy = b0;
            for (uint32_t j = b0; j < b1; j++)
                if (m->weights[j] > m->weights[heavy])
                    heavy = j;
            dq pivot = matrix_to_dq(matrices + 12 * (size_t)m->bones[heavy]);
            dq blend = {{0, 0, 0, 0}, {0, 0, 0, 0}};
            dq aligned[SKL_MAX_INFLUENCES];
            int ambiguous = 0;
            for (uint32_t j = b0; j < b1 && j - b0 < SKL_MAX_INFLUENCES; j++) {
                dq q = matrix_to_dq(matrices + 12 * (size_t)m->bones[j]);
                double s = qdot(q.r, pivot.r) < 0 ? -1.0 : 1.0;
                for (int k = 0; k < 4; k++)
                    q.r[k] *= s, q.d[k] *= s;
                aligned[j - b0] = q;
                if (m->weights[j] > 0.0f)
                    for (uint32_t l = b0; l < j; l++)
                        if (m->weights[l] > 0.0f && qdot(aligned[l - b0].r, q.r) < 0.2)
                            ambiguous = 1;
                double w = (double)m->weights[j] / total;
                for (int k = 0; k < 4; k++)
                    blend.r[k] += w * q.r[k], blend.d[k] += w * q.d[k];
            }
            if (ambiguous)
                continue;
            double len = sqrt(qdot(blend.r, blend.r));
            for (int k = 0; k < 4; k++)
                blend.r[k] /= len, blend.d[k] /= len;
            /* p' = q p q* + 2 (d q*)_vec */
            double conj[4] = {blend.r[0], -blend.r[1], -blend.r[2], -blend.r[3]}, t[4];
            quat_mul(blend.d, conj, t);
            quat_rotate(blend.r, p, rp);
            for (int k = 0; k < 3; k++)
                rp[k] += 2.0 * t[k + 1];
            quat_rotate(blend.r, n, rn);
            unit3(rn);
        }
        double ep = err3(rp, positions + 3 * i);
        out.max_pos_error = ep > out.max_pos_error ? ep : out.max_pos_error;
        if (normals) {
            double en = err3(rn, normals + 3 * i);
            out.max_normal_error = en > out.max_normal_error ? en : out.max_normal_error;
        }
        out.checked++;
    }
    return out;
}
