/* mac runtime: the tick of an exactly linearizing law (every mac.laws.base.ControlLaw).
 *
 * Per tick (seed 001, Fig. 2):
 *   z = T(x)                                  generated: MAC_LIN (with A, b)
 *   e_i = z_i - [y_d, .., y_d^(r_i - 1)]      (001, eq. 13), per output its integrator chain
 *   v = y_d^(r) - k e - K_lq(t) e             pole placement + command generator + LQ
 *                                             correction (001, eq. 9-16)
 *   A w = v - b                               decoupling (000, eq. 11-12), w = alpha_w + beta_w v
 *   K_j x_j = P_j w + c_j                     closed chain only: each arm's joint
 *                                             accelerations and the grasp's share of the
 *                                             object wrench, solved by LU (000, eq. 12)
 *   (force outputs: the sensor values meas enter lin, 001 eq. 17-19: see mac.laws.hybrid)
 *   tau = u(q, qd, w[, x])                    generated: MAC_U, the input map; one arm:
 *                                             tau = M w + C qd + G (one Newton-Euler pass);
 *                                             closed chain: the load distribution of the
 *                                             generalized force (000, eq. 12; 002, eq. 37)
 * Sizes: NY outputs, NW = dim w (joint or object accelerations), NU torques.
 *
 * Included after csrc/mac_runtime.inc (mac_finite, MAC_CW).  What only some laws use comes
 * from the parts mac.emit fills this file's slots with: a line "slot NAME" in a marker comment
 * (the at-sign kind) is replaced by the sections NAME of the parts, in the order the law gives
 * them (mac.laws.protocol.Law.runtime); a slot "NAME {" .. "}" keeps its lines where no part
 * fills it.  Alone (every slot at its default) this is the runtime of one arm in task space.
 */
#define MAC_IDX(i, j, rows) ((j) * (rows) + (i)) /* CasADi matrices are column-major */
#if MAC_REAL_IS_FLOAT
#define MAC_FLOOR floorf
#define MAC_SQRT sqrtf
#define MAC_LOG1P log1pf
#else
#define MAC_FLOOR floor
#define MAC_SQRT sqrt
#define MAC_LOG1P log1p
#endif

static mac_real mac_wrap(mac_real a) {
  /* angle difference into (-pi, pi] */
  const mac_real two_pi = (mac_real)6.283185307179586476925;
  const mac_real pi = (mac_real)3.141592653589793238462;
  if (a > pi || a <= -pi) a -= two_pi * MAC_FLOOR((a + pi) / two_pi);
  if (a <= -pi) a += two_pi;
  return a;
}

static mac_real mac_abs(mac_real x) { return x < 0 ? -x : x; }

/* 1 when the sum of x[0..n-1] is finite, for the generated functions' results (the tick's
 * inputs and torques keep mac_finite's exact test).  A NaN or inf term makes the sum NaN or
 * inf whatever the others are (inf + finite = inf, inf - inf = NaN), so no non-finite value
 * passes; a false alarm needs finite values within a factor of about n of the largest
 * finite (1.8e308 / n double, 3.4e38 / n float) whose sum overflows, and reads as a
 * non-finite result: the tick holds the last torque, never gives a non-finite one.  One
 * addition a value (four sums, so that they pipeline), against mac_finite's three integer
 * operations; the sum's bits are read as mac_finite reads them, so -ffast-math (which may
 * reorder the sum, not drop it) keeps the test. */
static int mac_finite_sum(const mac_real *x, int n) {
  mac_real s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  int i;
  for (i = 0; i + 4 <= n; i += 4) {
    s0 += x[i];
    s1 += x[i + 1];
    s2 += x[i + 2];
    s3 += x[i + 3];
  }
  for (; i < n; ++i) s0 += x[i];
  s0 = (s0 + s1) + (s2 + s3);
  return mac_finite(&s0, 1);
}

/* mac_lu(a, piv) (0 on a zero pivot), mac_lu_solve(a, piv, x) and mac_lu_growth(a) (the
 * conditioning estimate's |M^-1|^2 lower bound) for the NYB x NYB decoupling blocks:
 * emitted unrolled for their size (mac.emit.lu_kernels); mac_ldl(a, piv), the
 * positive definite systems' factorization in the same layout (mac.emit.ldl_kernel) */
#include MAC_LU_KERNELS


/* Evaluate the generated linearization at x = (q, qd[, xe]) and the sensor values w->meas:
 * A, b (b + A H with a null-space term H), z = T(x) [, H] [, aux: values the input map
 * reuses, such as cos/sin of q and the measured wrench's joint torques] [, the closed
 * chain's block systems K, P, c] [, the force outputs' contact flags].  xe: the state beyond
 * (q, qd) (MAC_NXE values; unused when there is none).  Returns 1 when anything came out
 * non-finite. */
static int mac_eval_lin(MAC_WORK *w, const mac_real *q, const mac_real *qd, const mac_real *xe) {
  const mac_real *arg[MAC_LIN_SZ_ARG];
  mac_real *res[MAC_LIN_SZ_RES];
  int k = 3, ok, a = 2;
  arg[0] = q;
  arg[1] = qd;
  /*@ slot lin_xe { */
  (void)xe;
  /*@ } */
  /*@ slot lin_args */
  (void)a;
  res[0] = w->A;
  res[1] = w->b;
  res[2] = w->z;
#if MAC_HAS_NULL
  res[k++] = w->H;
#endif
#if MAC_NAUX
  res[k++] = w->aux;
#endif
  /*@ slot lin_results */
  (void)k;
  if (MAC_LIN(arg, res, MAC_CIW(w), MAC_CW(w), 0) != 0) return 1;
  /* finite inputs can still overflow inside, or meet an output map that divides by an exact 0 */
  ok = mac_finite_sum(w->A, MAC_NA) & mac_finite_sum(w->b, MAC_NY) & mac_finite_sum(w->z, MAC_NZ);
#if MAC_NAUX
  ok &= mac_finite_sum(w->aux, MAC_NAUX);
#endif
#if MAC_HAS_NULL
  ok &= mac_finite_sum(w->H, MAC_NW);
#endif
  /*@ slot lin_finite */
  return !ok;
}

/* G = A A' (NYB x NYB) of the NYB x nw matrix A; returns its trace.  G is symmetric: each
 * entry below the diagonal is summed once and mirrored (the same sum, term by term, as its
 * mirror's: the products commute exactly).  A redundant block's width has the unrolled
 * kernel of mac.emit.gram_kernel (the same sums). */
static mac_real mac_gram(const mac_real *A, int nw, mac_real *G) {
  int i, j, k;
  mac_real tr = 0;
#ifdef MAC_LU_GRAM
  if (mac_lu_gram(A, nw, G, &tr)) return tr;
#endif
  for (j = 0; j < MAC_NYB; ++j)
    for (i = j; i < MAC_NYB; ++i) {
      mac_real s = 0;
      for (k = 0; k < nw; ++k) s += A[MAC_IDX(i, k, MAC_NYB)] * A[MAC_IDX(j, k, MAC_NYB)];
      G[MAC_IDX(i, j, MAC_NYB)] = G[MAC_IDX(j, i, MAC_NYB)] = s;
    }
  for (i = 0; i < MAC_NYB; ++i) tr += G[MAC_IDX(i, i, MAC_NYB)];
  return tr;
}

/* The damped least-squares factorization of A, for a conditioning estimate c below the
 * threshold eps: G = A A' + lambda^2 I with a damping that grows from 0 at eps to its
 * maximum at c = 0 (Wampler 1986; Nakamura & Hanafusa 1986; Chiaverini 1997):
 * lambda^2 = lambda_max^2 (1 - (c / eps)^2), lambda_max^2 = MAC_DLS_DAMPING mean diag. */
static void mac_damp_system(const mac_real *A, int nw, mac_real c, mac_real *G, int *piv) {
  int i;
  mac_real r = c / (mac_real)MAC_SINGULAR_THRESHOLD, lam2;
  mac_real tr = mac_gram(A, nw, G);
  if (!(r > 0)) r = 0; /* NaN estimate: full damping */
  lam2 = (mac_real)MAC_DLS_DAMPING * (tr / MAC_NYB + (mac_real)1e-30) * (1 - r * r);
  for (i = 0; i < MAC_NYB; ++i) G[MAC_IDX(i, i, MAC_NYB)] += lam2;
  /* A A' + l^2 I is positive definite: LDL' without pivoting.  Where round-off leaves a
   * pivot <= 0 (l^2 -> 0 at the threshold, float), or G is not finite, the LU with partial
   * pivoting factors it as before: its zero or NaN pivots make the solve non-finite, which the
   * tick's checks catch. */
  if (mac_ldl(G, piv)) return;
  (void)mac_gram(A, nw, G);
  for (i = 0; i < MAC_NYB; ++i) G[MAC_IDX(i, i, MAC_NYB)] += lam2;
  (void)mac_lu(G, piv);
}

/*@ slot factor_system_begin */
/* Factor the system of the NYB x nw matrix A into G, piv: the LU of G = A A' (= A when
 * square; the minimum-norm inverse A^+ = A' (A A')^-1 otherwise, 000 eq. 12), damped when
 * its conditioning estimate *cond is below the threshold.  Returns 1 when damped.  spd: A is
 * square and symmetric positive (semi)definite by construction (a closed chain's J J'
 * block), factored by LDL' as a redundant A's G is.
 *
 * A redundant A's G is positive semidefinite: it is factored by LDL' (mac_ldl, no pivoting,
 * about half the LU's operations).  A pivot d_k <= 0 (or NaN) reads as an estimate of 0, as
 * the LU's zero pivot does: in exact arithmetic d_k >= lambda_min(G) >= 0, so only round-off
 * larger than lambda_min(G) gives one, where sigma_min(A) / sigma_max(A) is of the order of
 * sqrt(macheps) (1e-8 double, 3e-4 float), below the thresholds' defaults (1e-6, 1e-3).  A
 * tiny positive pivot needs no test of its own: (G^-1)_kk >= 1 / d_k, and the estimate below
 * sees it as it sees the LU's small pivots.
 *
 * *cond = s / |A|_F estimates sigma_min(A) / sigma_max(A): s >= sigma_min is
 * 1 / sqrt(mac_lu_growth) (square A; the square root of G's for a redundant A,
 * sigma_min(A)^2 = sigma_min(A A')), and |A|_F lies between sigma_max and
 * sqrt(NYB) sigma_max; the two errors point in opposite directions, so c is within a small
 * factor of sigma_min / sigma_max either way (measured 0.49-1.03 near the singular sets of
 * three arms, up to 2.5 above on random matrices).  It replaces the ratio of LU pivots,
 * which read up to 4,000x above the true value (a PUMA 560 at its wrist: 2.6e-6 against
 * 2.1e-7). */
static int mac_factor_system(const mac_real *A, int nw, int spd, mac_real *G, int *piv, mac_real *cond) {
  int i;
  mac_real fro2 = 0, inv2;
  if (nw == MAC_NYB) {
    for (i = 0; i < MAC_NYB * MAC_NYB; ++i) {
      G[i] = A[i];
      fro2 += A[i] * A[i];
    }
    /* a zero pivot (LDL': not positive): singular to working precision */
    inv2 = (spd ? mac_ldl(G, piv) : mac_lu(G, piv) > 0) ? mac_lu_growth(G) : 0;
  } else {
    fro2 = mac_gram(A, nw, G); /* trace(A A') = |A|_F^2 */
    inv2 = mac_ldl(G, piv) ? mac_lu_growth(G) : 0;
  }
  /* an overflowing growth gives 0 too */
  *cond = !(inv2 > 0) ? 0 : nw == MAC_NYB ? MAC_SQRT(1 / (fro2 * inv2)) : MAC_SQRT(1 / (fro2 * MAC_SQRT(inv2)));
  if (*cond >= (mac_real)MAC_SINGULAR_THRESHOLD) return 0;
  mac_damp_system(A, nw, *cond, G, piv);
  return 1;
}
/*@ slot factor_system_end */

/* x (length NYB) -> out (length nw) = A^+ x with the factorization of mac_factor_system:
 * G^-1 x when square and undamped, else A' G^-1 x. */
static void mac_apply_system(const mac_real *A, int nw, const mac_real *G, const int *piv, int damped,
                             const mac_real *x, mac_real *out) {
  int i, k;
  mac_real lam[MAC_NYB];
  if (nw == MAC_NYB && !damped) {
    for (i = 0; i < MAC_NYB; ++i) out[i] = x[i];
    mac_lu_solve(G, piv, out);
    return;
  }
  for (i = 0; i < MAC_NYB; ++i) lam[i] = x[i];
  mac_lu_solve(G, piv, lam);
  for (k = 0; k < nw; ++k) {
    mac_real s = 0;
    for (i = 0; i < MAC_NYB; ++i) s += A[MAC_IDX(i, k, MAC_NYB)] * lam[i];
    out[k] = s;
  }
}

/* Decoupling block b of A: NYB rows (one arm's outputs when the arms are independent, else
 * all of them) and the columns mac_db_col[b] .. mac_db_col[b + 1] - 1, stacked column-major */
#define MAC_DB_A(w, b) ((w)->A + MAC_NYB * mac_db_col[b])
#define MAC_DB_NW(b) (mac_db_col[(b) + 1] - mac_db_col[b])

/* The decoupling system A w = x (000, eq. 11-12) block by block (independent arms: one
 * arm's singularity damps that arm only); for a closed chain also its block systems.
 * Returns 1 when any of them is damped. */
static int mac_factor(MAC_WORK *w) {
  int singular = 0, b;
  /*@ slot factor { */
  for (b = 0; b < MAC_NDB; ++b) {
    mac_real c;
    w->dsingular[b] = mac_factor_system(MAC_DB_A(w, b), MAC_DB_NW(b), 0, w->G + b * MAC_NYB * MAC_NYB,
                                        w->piv + b * MAC_NYB, &c);
    if (b == 0 || c < w->cond) w->cond = c;
    singular |= w->dsingular[b];
  }
  /*@ } */
  /*@ slot factor_more */
  return singular;
}

/* x (NY) -> wv (NW) = A^+ x with the factorization of mac_factor (or the closed-form A^-1) */
static void mac_apply_inverse(MAC_WORK *w, const mac_real *x, mac_real *wv) {
  int b;
  /*@ slot apply_inverse */
  for (b = 0; b < MAC_NDB; ++b)
    mac_apply_system(MAC_DB_A(w, b), MAC_DB_NW(b), w->G + b * MAC_NYB * MAC_NYB, w->piv + b * MAC_NYB,
                     w->dsingular[b], x + b * MAC_NYB, wv + mac_db_col[b]);
}

/* wv = A^+ (v - b) + (I - A^+ A) H, the null-space term of a redundant A (000, eq. 12), with
 * one solve: A^+ is linear (also when damped), so this is A^+ (v - b - A H) + H; lin's b is
 * b + A H already (mac.emit; A H in the law's closed form, mac.laws.base.ControlLaw.AH), so
 * x = v - b - A H comes in.  Without a null-space term wv = A^+ x. */
static void mac_solve_with_null(MAC_WORK *w, const mac_real *x, mac_real *wv) {
  mac_apply_inverse(w, x, wv);
#if MAC_HAS_NULL
  {
    int k;
    for (k = 0; k < MAC_NW; ++k) wv[k] += w->H[k];
  }
#endif
}

/* tau = u(q, qd, wv): the generated input map.  A closed chain first solves its block
 * systems K_j x_j = P_j wv + c_j (each arm's joint accelerations and the grasp's share of
 * the object wrench, 000 eq. 12) with the factors of mac_factor. */
static void mac_output(MAC_WORK *w, const mac_real *q, const mac_real *qd, const mac_real *xe,
                       const mac_real *wv, mac_real *tau) {
  const mac_real *arg[MAC_LIN_SZ_ARG];
  mac_real *res[MAC_LIN_SZ_RES];
  int k = 2;
  /*@ slot output_locals */
  (void)w; /* unused when the input map needs no work vector, aux or blocks */
  /*@ slot output_blocks */
  arg[0] = q;
  arg[1] = qd;
  /*@ slot output_xe { */
  (void)xe;
  /*@ } */
  arg[k++] = wv;
#if MAC_NAUX
  arg[k++] = w->aux;
#endif
  /*@ slot output_args */
  (void)k;
  res[0] = tau;
  MAC_U(arg, res, MAC_CIW(w), MAC_CW(w), 0);
}

#ifndef MAC_LQ_RUNTIME /* runtime poles: the tick reads the steady gain of csrc/mac_params.inc */
/* K (MAC_RSUM): the gains of a table of n rows (tab, MAC_RSUM columns) at time t, over
 * [0, T]: uniform in t (tw = 0) or in the warped time 1 - log1p((T - t) / tw) invl, dense near
 * the horizon T where the gain changes fastest (mac.design, lq_grid 'log'); linear
 * interpolation between rows, held past the ends */
static void mac_table_gain(mac_real t, const mac_real *tab, int n, mac_real T, mac_real tw, mac_real invl,
                           mac_real *K) {
  int j, i0;
  mac_real s, f;
  if (n == 1) {
    for (j = 0; j < MAC_RSUM; ++j) K[j] = tab[j];
    return;
  }
  if (tw > 0) {
    mac_real tau = T - t;
    if (!(tau > 0)) tau = 0;
    if (tau > T) tau = T;
    s = (1 - MAC_LOG1P(tau / tw) * invl) * (mac_real)(n - 1);
  } else {
    s = t / T * (mac_real)(n - 1);
  }
  if (!(s > 0)) s = 0;
  if (s > (mac_real)(n - 1)) s = (mac_real)(n - 1);
  i0 = (int)s;
  if (i0 > n - 2) i0 = n - 2;
  f = s - (mac_real)i0;
  for (j = 0; j < MAC_RSUM; ++j) K[j] = (1 - f) * tab[MAC_RSUM * i0 + j] + f * tab[MAC_RSUM * (i0 + 1) + j];
}

/* K (MAC_RSUM): the LQ correction gains of every relative degree's channel at time t, the
 * channel of relative degree r in columns mac_kcol[i] .. + r - 1 (001, eq. 15-16) */
static void mac_lq_gain(mac_real t, mac_real *K) {
#if MAC_LQ_LOG
  mac_table_gain(t, mac_lq_k, MAC_LQ_N, (mac_real)MAC_LQ_T, (mac_real)MAC_LQ_TW, (mac_real)MAC_LQ_INVL, K);
#else
  mac_table_gain(t, mac_lq_k, MAC_LQ_N, (mac_real)MAC_LQ_T, 0, 0, K);
#endif
}
#endif

void MAC_FN(init)(MAC_WORK *w) {
  int i;
  if (!w) return;
  for (i = 0; i < MAC_NU; ++i) w->tau_last[i] = 0;
  /*@ slot init */
  w->cond = 1;
#if MAC_HOLD_PREDICT
  w->u_valid = 0;
#endif
}

/*@ slot functions */

/* tau = the last good torque, and the status to return with it */
static int mac_hold(MAC_WORK *w, mac_real *tau, int status) {
  int i;
  for (i = 0; i < MAC_NU; ++i) tau[i] = w->tau_last[i];
#if MAC_HOLD_PREDICT
  w->u_valid = 0; /* the next fresh tick starts the extrapolation anew */
#endif
  return status;
}

/* A step with a null argument writes nothing; the tick it skips ends the hold
 * compensation's sequence (the next tick is not extrapolated against an older one). */
static int mac_bad_argument(MAC_WORK *w) {
#if MAC_HOLD_PREDICT
  if (w) w->u_valid = 0;
#else
  (void)w;
#endif
  return MAC_STATUS_BAD_ARGUMENT;
}

/* alpha = 0, beta = 0, and the status to return with them */
static int mac_zero_feedback(mac_real *alpha, mac_real *beta, int status) {
  int i;
  for (i = 0; i < MAC_NU; ++i) alpha[i] = 0;
  for (i = 0; i < MAC_NU * MAC_NY; ++i) beta[i] = 0;
  return status;
}

size_t MAC_FN(work_size)(void) { return sizeof(MAC_WORK); }

mac_real MAC_FN(conditioning)(const MAC_WORK *w) { return w ? w->cond : 0; }

/* One tick of the law: x = (q, qd); ref[j][i] = y_i^(j), j <= MAC_RMAX (only j <= r_i are
 * read).  Output i is a chain of r_i = mac_r[i] integrators with z_i = [y_i .. y_i^(r_i - 1)]
 * at z[mac_zoff[i]]; its error e_i = z_i - ref (the angle wrapped) closes it as
 *   v_i = y_d^(r) - sum_j k_j e^(j) - sum_j K_lq,j(t) e^(j)      (001, eq. 9-16)
 * and A w = v - b, b = L_f^r h, decouples the channels (000, eq. 11-12). */
static int mac_tick(MAC_WORK *w, mac_real t, const mac_real *q, const mac_real *qd, const mac_real *xe,
                    const mac_real *const *ref, const mac_real *meas, mac_real *tau) {
  int i, j, status = MAC_STATUS_OK;
  mac_real K[MAC_RSUM], rhs[MAC_NY], wv[MAC_NW];
  /*@ slot tick_locals */
  int ok = mac_finite(&t, 1) & mac_finite(q, MAC_NQ) & mac_finite(qd, MAC_NQ);
  /*@ slot tick_finite */
  for (j = 0; j <= MAC_RMAX; ++j) ok &= mac_finite(ref[j], MAC_NYR);
  if (!ok) return mac_hold(w, tau, MAC_STATUS_NONFINITE_INPUT | MAC_STATUS_HELD);
  /*@ slot tick_sensors { */
  (void)meas;
  /*@ } */
  /* finite inputs, non-finite linearization: an overflow inside, or an exact 0 divisor;
   * the sensors' bits stay with it */
  if (mac_eval_lin(w, q, qd, xe) != 0) return mac_hold(w, tau, status | MAC_STATUS_NONFINITE_INTERNAL | MAC_STATUS_HELD);
  /*@ slot tick_status */
#ifdef MAC_LQ_RUNTIME /* the steady gain of the runtime poles (csrc/mac_params.inc) */
  for (j = 0; j < MAC_RSUM; ++j) K[j] = w->lqk[j];
#else
  mac_lq_gain(t, K);
#endif
  /*@ slot tick_channels { */
#define MAC_REF(j) ref[j][i]
  /*@ } */
  for (i = 0; i < MAC_NY; ++i) {
#if MAC_RUNIFORM /* one relative degree for every output: the loops unroll */
    const int r = MAC_RUNIFORM, off = MAC_RUNIFORM * i, col = 0;
#else
    const int r = mac_r[i], off = mac_zoff[i], col = mac_kcol[i];
#endif
    /*@ slot channel_reference { */
    const mac_real *Kr = K;
    /*@ } */
    mac_real v = MAC_REF(r), lq = 0;
    /*@ slot channel_integral { */
    const int kc = col;
    /*@ } */
    for (j = 0; j < r; ++j) {
      mac_real e = w->z[off + j] - MAC_REF(j);
      if (j == 0 && mac_angle[i]) e = mac_wrap(e);
      /*@ slot channel_error */
      v -= mac_k[kc + j] * e;
      lq += Kr[kc + j] * e;
    }
    /*@ slot channel_v */
#if MAC_ROW_SCALE /* lin's rows i of A and b are scaled by mac_row_scale[i] (force outputs) */
    rhs[i] = (v - lq) * mac_row_scale[i] - w->b[i];
#else
    rhs[i] = v - lq - w->b[i];
#endif
  }
#undef MAC_REF
  if (mac_factor(w)) status |= MAC_STATUS_SINGULAR;
  mac_solve_with_null(w, rhs, wv);
  mac_output(w, q, qd, xe, wv, tau);
  /* a zero pivot (its reciprocal makes the solve non-finite) or an overflow */
  if (!mac_finite(tau, MAC_NU))
    return mac_hold(w, tau, (status & ~MAC_STATUS_SINGULAR) | MAC_STATUS_NONFINITE_INTERNAL | MAC_STATUS_HELD);
#if MAC_HOLD_PREDICT
  /* controller.hold_compensation: the zero-order hold applies u over the coming tick, so it
   * lags the continuous law by half a tick; u + (u - u_last) / 2 predicts the law at the
   * tick's middle (first-order hold extrapolation), leaving an error second order in the
   * period.  u_last: the law's own last output, before this extrapolation and the limits. */
  for (i = 0; i < MAC_NU; ++i) {
    mac_real raw = tau[i];
    if (w->u_valid) tau[i] = raw + (mac_real)0.5 * (raw - w->u_raw[i]);
    w->u_raw[i] = raw;
  }
  w->u_valid = 1;
  if (!mac_finite(tau, MAC_NU))
    return mac_hold(w, tau, (status & ~MAC_STATUS_SINGULAR) | MAC_STATUS_NONFINITE_INTERNAL | MAC_STATUS_HELD);
#endif
#if MAC_HAS_TORQUE_LIMITS
  for (i = 0; i < MAC_NU; ++i) {
    if (tau[i] > mac_tau_max[i]) { tau[i] = mac_tau_max[i]; status |= MAC_STATUS_SATURATED; }
    if (tau[i] < -mac_tau_max[i]) { tau[i] = -mac_tau_max[i]; status |= MAC_STATUS_SATURATED; }
  }
#endif
  for (i = 0; i < MAC_NU; ++i) w->tau_last[i] = tau[i];
  /*@ slot tick_commit */
  return status;
}

/*@ slot step { */
#if MAC_RMAX == 2
int MAC_FN(step)(MAC_WORK *w, mac_real t, const mac_real *q, const mac_real *qd,
                 const mac_real *yd, const mac_real *yd_dot, const mac_real *yd_ddot,
                 mac_real *tau) {
  const mac_real *ref[3];
  if (!w || !q || !qd || !yd || !yd_dot || !yd_ddot || !tau) return mac_bad_argument(w);
  ref[0] = yd;
  ref[1] = yd_dot;
  ref[2] = yd_ddot;
  return mac_tick(w, t, q, qd, (const mac_real *)0, ref, (const mac_real *)0, tau);
}
#endif
/*@ } */

int MAC_FN(step_x)(MAC_WORK *w, mac_real t, const mac_real *x, const mac_real *ref, const mac_real *meas,
                   mac_real *u) {
  mac_real cols[(MAC_RMAX + 1) * MAC_NYR];
  const mac_real *rc[MAC_RMAX + 1];
  int i, j;
  if (!w || !x || !ref || !u || (MAC_NMEAS > 0 && !meas)) return mac_bad_argument(w);
  /* ref is NY rows of RMAX + 1 values; the tick reads one column per derivative */
  for (j = 0; j <= MAC_RMAX; ++j) {
    for (i = 0; i < MAC_NYR; ++i) cols[j * MAC_NYR + i] = ref[i * (MAC_RMAX + 1) + j];
    rc[j] = cols + j * MAC_NYR;
  }
  return mac_tick(w, t, x, x + MAC_NQ, x + 2 * MAC_NQ, rc, meas, u); /* x = [q, qd[, xe]] */
}

/* alpha, beta and z at x = (q, qd[, xe]) */
static int mac_feedback(MAC_WORK *w, const mac_real *q, const mac_real *qd, const mac_real *xe,
                        mac_real *alpha, mac_real *beta, mac_real *z) {
  int i, j, status = MAC_STATUS_OK;
  mac_real x[MAC_NY], wv[MAC_NW], col[MAC_NU], d0[MAC_NU];
  int ok = mac_finite(q, MAC_NQ) & mac_finite(qd, MAC_NQ);
  /*@ slot feedback_finite */
  (void)mac_zero_feedback(alpha, beta, 0);
  for (i = 0; i < MAC_NZ; ++i) z[i] = 0;
  if (!ok) return MAC_STATUS_NONFINITE_INPUT;
  /*@ slot feedback_sensors */
  if (mac_eval_lin(w, q, qd, xe) != 0) return MAC_STATUS_NONFINITE_INTERNAL;
  if (mac_factor(w)) status |= MAC_STATUS_SINGULAR;
  for (i = 0; i < MAC_NY; ++i) x[i] = -w->b[i];
  mac_solve_with_null(w, x, wv);
  mac_output(w, q, qd, xe, wv, alpha); /* alpha = u(-A^+ b + (I - A^+ A) H)   (000, eq. 11-12) */
  for (i = 0; i < MAC_NW; ++i) wv[i] = 0;
  mac_output(w, q, qd, xe, wv, d0);    /* u is affine in w: u(w) = N w + d, d0 = u(0) */
  for (j = 0; j < MAC_NY; ++j) {
#if MAC_ROW_SCALE
    for (i = 0; i < MAC_NY; ++i) x[i] = i == j ? mac_row_scale[j] : 0;
#else
    for (i = 0; i < MAC_NY; ++i) x[i] = (i == j);
#endif
    mac_apply_inverse(w, x, wv);
    mac_output(w, q, qd, xe, wv, col);
    for (i = 0; i < MAC_NU; ++i) beta[MAC_IDX(i, j, MAC_NU)] = col[i] - d0[i]; /* beta = N A^+ (eq. 12) */
  }
  for (i = 0; i < MAC_NZ; ++i) z[i] = w->z[i];
  if (!mac_finite(alpha, MAC_NU) || !mac_finite(beta, MAC_NU * MAC_NY))
    return mac_zero_feedback(alpha, beta, (status & ~MAC_STATUS_SINGULAR) | MAC_STATUS_NONFINITE_INTERNAL);
  return status;
}

int MAC_FN(feedback_x)(MAC_WORK *w, const mac_real *x, mac_real *alpha, mac_real *beta, mac_real *z) {
  if (!w || !x || !alpha || !beta || !z) return MAC_STATUS_BAD_ARGUMENT;
  return mac_feedback(w, x, x + MAC_NQ, x + 2 * MAC_NQ, alpha, beta, z);
}

/*@ slot feedback { */
int MAC_FN(feedback)(MAC_WORK *w, const mac_real *q, const mac_real *qd, mac_real *alpha,
                     mac_real *beta, mac_real *z) {
  if (!w || !q || !qd || !alpha || !beta || !z) return MAC_STATUS_BAD_ARGUMENT;
  return mac_feedback(w, q, qd, (const mac_real *)0, alpha, beta, z);
}
/*@ } */
