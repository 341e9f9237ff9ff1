/* mac runtime part: runtime parameters (codegen.runtime_parameters).  The MAC_NP values live
 * in the work struct (w->prm): lin and u take them as their last input, so the model follows
 * them on the next tick (001 notes the feedback is updated algebraically when the load
 * changes).  Each arm's payload is 10 entries: mass (kg), centre of mass (3, m, tip frame) and
 * inertia about it (xx, xy, xz, yy, yz, zz; kg m^2, tip-frame axes); the payloads come first
 * (MAC_NPAYLOAD entries), then the held object's mass (at MAC_OBJECT_MASS_AT) and inertia about
 * its centre of mass (6 entries at MAC_OBJECT_INERTIA_AT, the same order, object-frame axes).
 * With MAC_POLES_AT, p[MAC_POLES_AT] and the next are controller.poles' zeta and omega_n, and
 * the pole gains are w->kg (mac_k names them in the tick), recomputed by <name>_set_params.
 * <name>_init sets the file's values; <name>_set_params checks a whole set and copies it, or
 * changes nothing.
 * Appended after the law's parts by mac.emit (its inputs come last). */

/*@ lin_args */
  arg[a++] = w->prm;

/*@ output_args */
  arg[k++] = w->prm;

/*@ init */
  for (i = 0; i < MAC_NP; ++i) w->prm[i] = mac_param_default[i];
#ifdef MAC_POLES_AT
  for (i = 0; i < MAC_RSUM; ++i) w->kg[i] = mac_k_file[i];
#endif
#ifdef MAC_LQ_RUNTIME
  for (i = 0; i < MAC_RSUM; ++i) w->lqk[i] = mac_lq_k[i]; /* the file's steady gain (one row) */
#endif

/*@ functions */
#if MAC_NPAYLOAD > 0 || defined(MAC_OBJECT_INERTIA_AT)
/* 1 when the 6 entries I (xx, xy, xz, yy, yz, zz) are a rigid body's inertia about its centre
 * of mass: positive semidefinite (its diagonal, its principal 2 x 2 minors and its determinant
 * >= 0, to a round-off of MAC_PARAM_RTOL of its trace) with moments at most
 * MAC_PARAM_MAX_INERTIA that satisfy the triangle inequality (xx + yy >= zz: 2 int z^2 dm >= 0,
 * in every frame, for every pair) unless MAC_PARAM_PHYSICAL is 0 (a planar task, where only the
 * moment about the plane's normal acts and files leave the others as placeholders, as the
 * system file's own check) */
static int mac_inertia_ok(const mac_real *I) {
  const mac_real xx = I[0], xy = I[1], xz = I[2], yy = I[3], yz = I[4], zz = I[5];
  const mac_real e = (mac_real)MAC_PARAM_RTOL * (xx + yy + zz);
  mac_real det;
  if (!(xx >= 0 && yy >= 0 && zz >= 0)) return 0;
  if (!(xx <= (mac_real)MAC_PARAM_MAX_INERTIA && yy <= (mac_real)MAC_PARAM_MAX_INERTIA &&
        zz <= (mac_real)MAC_PARAM_MAX_INERTIA)) return 0;
  if (MAC_PARAM_PHYSICAL && (xx + yy < zz - e || yy + zz < xx - e || zz + xx < yy - e)) return 0;
  if (xx * yy - xy * xy < -e * e || yy * zz - yz * yz < -e * e || xx * zz - xz * xz < -e * e) return 0;
  det = xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz);
  return det >= -e * e * e;
}
#endif

#if MAC_NPAYLOAD > 0
/* 1 when the 10 entries p of a payload describe a rigid body: 0 <= mass <= MAC_PARAM_MAX_MASS,
 * |com| <= MAC_PARAM_MAX_LENGTH per axis, an inertia about it that mac_inertia_ok accepts */
static int mac_payload_ok(const mac_real *p) {
  int i;
  if (!(p[0] >= 0 && p[0] <= (mac_real)MAC_PARAM_MAX_MASS)) return 0;
  for (i = 1; i < 4; ++i)
    if (!(mac_abs(p[i]) <= (mac_real)MAC_PARAM_MAX_LENGTH)) return 0;
  return mac_inertia_ok(p + 4);
}
#endif

#ifdef MAC_POLES_AT
/* The pole gains of every channel degree mac_deg[d] (columns in that order, as mac_k): the
 * coefficients c_0 .. c_{r-1} of (s^2 + 2 zeta wn s + wn^2)(s + wn)^(r - 2), or s + wn for
 * r = 1, on [e, e', ..., e^(r - 1)] (001, eq. 9-10; mac.design.design_channel) */
static void mac_pole_gains(mac_real zeta, mac_real wn, mac_real *k) {
  int d, i, j, col = 0;
  mac_real c[MAC_RSUM + 2];
  for (d = 0; d < MAC_NDEG; ++d) {
    const int r = mac_deg[d];
    if (r == 1) {
      k[col++] = wn;
      continue;
    }
    c[0] = wn * wn;
    c[1] = 2 * zeta * wn;
    c[2] = 1;
    for (i = 2; i < r; ++i) { /* times (s + wn): degree i -> i + 1 */
      c[i + 1] = c[i];
      for (j = i; j > 0; --j) c[j] = c[j - 1] + wn * c[j];
      c[0] *= wn;
    }
    for (j = 0; j < r; ++j) k[col++] = c[j];
  }
}
#endif

#ifdef MAC_LQ_RUNTIME
/* The steady LQ gain K of the channels (all of relative degree 2: mac.emit allows no other
 * with runtime poles and the LQ loop) with pole gains k = [k0, k1] (as mac_k): K = R^-1 b' P,
 * P the stabilizing solution of A'P + PA - P b R^-1 b'P + Q = 0 for A the channel's closed
 * loop e'' = -k0 e - k1 e', b = e_2, Q = diag(q, q_rate), R = r (001, eq. 16; mac.design's
 * control.lqr).  In closed form: the closed loop A - bK has the stable roots of
 * a(s) a(-s) + (q - q_rate s^2) / R (Chang-Letov), a(s) = s^2 + k1 s + k0, which are those of
 * s^2 + c1 s + c0 with c0 = sqrt(k0^2 + q / R), c1 = sqrt(k1^2 - 2 k0 + 2 c0 + q_rate / R);
 * K = [c0 - k0, c1 - k1], written without the differences' cancellation (each a quotient of
 * positive terms). */
static void mac_lq_steady(const mac_real *k, mac_real *K) {
  const mac_real qr = (mac_real)MAC_LQ_QW / (mac_real)MAC_LQ_RW;
  const mac_real qd = (mac_real)MAC_LQ_QRATE / (mac_real)MAC_LQ_RW;
  const mac_real d0 = qr / (MAC_SQRT(k[0] * k[0] + qr) + k[0]);
  K[0] = d0;
  K[1] = (2 * d0 + qd) / (MAC_SQRT(k[1] * k[1] + 2 * d0 + qd) + k[1]);
}
#endif

int MAC_FN(set_params)(MAC_WORK *w, const mac_real *p) {
  int i;
#ifdef MAC_POLES_AT
  mac_real kg[MAC_RSUM];
#endif
#ifdef MAC_LQ_RUNTIME
  mac_real lqk[MAC_RSUM];
#endif
  if (!w || !p) return MAC_STATUS_BAD_ARGUMENT;
  if (!mac_finite(p, MAC_NP)) return MAC_STATUS_NONFINITE_INPUT;
#if MAC_NPAYLOAD > 0
  for (i = 0; i < MAC_NPAYLOAD; i += 10)
    if (!mac_payload_ok(p + i)) return MAC_STATUS_IMPLAUSIBLE_INPUT;
#endif
#ifdef MAC_OBJECT_MASS_AT
  /* the held object's mass in (0, MAC_PARAM_MAX_MASS] (the schema's object.mass) */
  if (!(p[MAC_OBJECT_MASS_AT] > 0 && p[MAC_OBJECT_MASS_AT] <= (mac_real)MAC_PARAM_MAX_MASS))
    return MAC_STATUS_IMPLAUSIBLE_INPUT;
#endif
#ifdef MAC_OBJECT_INERTIA_AT
  if (!mac_inertia_ok(p + MAC_OBJECT_INERTIA_AT)) return MAC_STATUS_IMPLAUSIBLE_INPUT;
#endif
#ifdef MAC_POLES_AT
  /* zeta in (0, MAC_ZETA_MAX], omega_n in [MAC_OMEGA_MIN, MAC_OMEGA_MAX] (the schema's ranges) */
  if (!(p[MAC_POLES_AT] > 0 && p[MAC_POLES_AT] <= (mac_real)MAC_ZETA_MAX &&
        p[MAC_POLES_AT + 1] >= (mac_real)MAC_OMEGA_MIN && p[MAC_POLES_AT + 1] <= (mac_real)MAC_OMEGA_MAX))
    return MAC_STATUS_IMPLAUSIBLE_INPUT;
  mac_pole_gains(p[MAC_POLES_AT], p[MAC_POLES_AT + 1], kg);
  if (!mac_finite(kg, MAC_RSUM)) return MAC_STATUS_IMPLAUSIBLE_INPUT;
#ifdef MAC_LQ_RUNTIME
  mac_lq_steady(kg, lqk);
  if (!mac_finite(lqk, MAC_RSUM)) return MAC_STATUS_IMPLAUSIBLE_INPUT;
  for (i = 0; i < MAC_RSUM; ++i) w->lqk[i] = lqk[i];
#endif
  for (i = 0; i < MAC_RSUM; ++i) w->kg[i] = kg[i];
#endif
  for (i = 0; i < MAC_NP; ++i) w->prm[i] = p[i]; /* the whole set, after every check */
  return MAC_STATUS_OK;
}

int MAC_FN(get_params)(const MAC_WORK *w, mac_real *p) {
  int i;
  if (!w || !p) return MAC_STATUS_BAD_ARGUMENT;
  for (i = 0; i < MAC_NP; ++i) p[i] = w->prm[i];
  return MAC_STATUS_OK;
}

/* MAC_PARAM_NAME_CASES: one "case i: return name;" per parameter (a switch, not a table of
 * pointers: no relocated data in a shared library) */
const char *MAC_FN(param_name)(int i) {
  switch (i) {
    MAC_PARAM_NAME_CASES
    default: return 0;
  }
}
