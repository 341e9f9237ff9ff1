/* mac runtime of a direct law: a controller that is not an exact linearization (seed 002's
 * variable structure, 003's adaptive sliding mode; mac.laws.base.DirectLaw).
 *
 * A direct law's runtime is csrc/mac_runtime.inc (mac_finite, MAC_CW) and this file
 * (mac.laws.base.DirectLaw.runtime_base; mac.emit assembles them).  The generated
 * MAC_LAW(x, ref, meas, state) -> (u, state_next, cond) computes the input and
 * the next persistent state (a force integral, the parameter estimates) in one pass; this part
 * keeps what every law has: argument, finite and plausibility checks, the held input and the status bits,
 * the torque limits, and the persistent state, committed only after a fresh, finite tick
 * that no limit clipped (a fault, or a saturated torque, keeps the last good state: no
 * wind-up, and the estimates never become non-finite).  C99, no malloc, no recursion, no
 * global mutable state.
 */

void MAC_FN(init)(MAC_WORK *w) {
  int i;
  if (!w) return;
  for (i = 0; i < MAC_NU; ++i) w->tau_last[i] = 0;
  for (i = 0; i < MAC_NS; ++i) w->state[i] = mac_state0[i];
  w->cond = 1;
}

void MAC_FN(reset)(MAC_WORK *w) { MAC_FN(init)(w); }

size_t MAC_FN(work_size)(void) { return sizeof(MAC_WORK); }

mac_real MAC_FN(conditioning)(const MAC_WORK *w) { return w ? w->cond : 0; }

/* u = the last good input, and the status to return with it */
static int mac_hold(MAC_WORK *w, mac_real *u, int status) {
  int i;
  for (i = 0; i < MAC_NU; ++i) u[i] = w->tau_last[i];
  return status;
}

int MAC_FN(step_x)(MAC_WORK *w, mac_real t, const mac_real *x, const mac_real *ref, const mac_real *meas,
                   mac_real *u) {
  const mac_real *arg[MAC_LAW_SZ_ARG];
  mac_real *res[MAC_LAW_SZ_RES];
/*@ slot direct_entry { */
  mac_real un[MAC_NU], sn[MAC_NS], ms[MAC_NMEAS], cond = 1;
  int i, status = MAC_STATUS_OK;
  if (!w || !x || !ref || !u || !meas) return MAC_STATUS_BAD_ARGUMENT;
/*@ } */
  if (!(mac_finite(&t, 1) & mac_finite(x, MAC_NX) & mac_finite(ref, MAC_NREF)))
    return mac_hold(w, u, MAC_STATUS_NONFINITE_INPUT | MAC_STATUS_HELD);
/*@ slot direct_meas { */
  /* a non-finite sensor value, or one outside its plausible range (a finite spike), reads its
   * reference instead: the force error 0 this tick, so that it enters neither the input nor
   * the persistent state (the force integral, the estimates) */
  for (i = 0; i < MAC_NMEAS; ++i) {
    int ok = mac_finite(meas + i, 1);
    int plausible = ok && meas[i] <= mac_meas_max[i] && meas[i] >= -mac_meas_max[i];
    ms[i] = plausible ? meas[i] : ref[mac_meas_ref[i]];
    if (!ok) status |= MAC_STATUS_NONFINITE_INPUT;
    else if (!plausible) status |= MAC_STATUS_IMPLAUSIBLE_INPUT;
  }
  arg[0] = x;
  arg[1] = ref;
  arg[2] = ms;
/*@ } */
  arg[3] = w->state;
  res[0] = un;
  res[1] = sn;
  res[2] = &cond;
  MAC_LAW(arg, res, MAC_CIW(w), MAC_CW(w), 0);
  if (!mac_finite(un, MAC_NU) || !mac_finite(sn, MAC_NS) || !mac_finite(&cond, 1))
    return mac_hold(w, u, status | MAC_STATUS_NONFINITE_INTERNAL | MAC_STATUS_HELD);
  w->cond = cond;
  if (cond < (mac_real)MAC_SINGULAR_THRESHOLD) status |= MAC_STATUS_SINGULAR;
  for (i = 0; i < MAC_NU; ++i) u[i] = un[i];
#if MAC_HAS_TORQUE_LIMITS
  for (i = 0; i < MAC_NU; ++i) {
    if (u[i] > mac_tau_max[i]) { u[i] = mac_tau_max[i]; status |= MAC_STATUS_SATURATED; }
    if (u[i] < -mac_tau_max[i]) { u[i] = -mac_tau_max[i]; status |= MAC_STATUS_SATURATED; }
  }
#endif
  for (i = 0; i < MAC_NU; ++i) w->tau_last[i] = u[i];
  if (!(status & MAC_STATUS_SATURATED))
    for (i = 0; i < MAC_NS; ++i) w->state[i] = sn[i];
  return status;
}

/* A direct law is not u = alpha + beta v: alpha and beta are zero (status NOT_AFFINE); z is the
 * measured coordinates of the outputs (each motion coordinate and its rate). */
int MAC_FN(feedback_x)(MAC_WORK *w, const mac_real *x, mac_real *alpha, mac_real *beta, mac_real *z) {
  const mac_real *arg[MAC_Z_SZ_ARG];
  mac_real *res[MAC_Z_SZ_RES];
  int i;
  if (!w || !x || !alpha || !beta || !z) return MAC_STATUS_BAD_ARGUMENT;
  for (i = 0; i < MAC_NU; ++i) alpha[i] = 0;
  for (i = 0; i < MAC_NU * MAC_NY; ++i) beta[i] = 0;
  for (i = 0; i < MAC_NZ; ++i) z[i] = 0;
  if (!mac_finite(x, MAC_NX)) return MAC_STATUS_NONFINITE_INPUT | MAC_STATUS_NOT_AFFINE;
  arg[0] = x;
  res[0] = z;
  MAC_ZF(arg, res, MAC_CIW(w), MAC_CW(w), 0);
  if (!mac_finite(z, MAC_NZ)) {
    for (i = 0; i < MAC_NZ; ++i) z[i] = 0;
    return MAC_STATUS_NONFINITE_INTERNAL | MAC_STATUS_NOT_AFFINE;
  }
  return MAC_STATUS_NOT_AFFINE;
}

/*@ slot direct_feedback { */
int MAC_FN(feedback)(MAC_WORK *w, const mac_real *q, const mac_real *qd, mac_real *alpha, mac_real *beta,
                     mac_real *z) {
  mac_real x[MAC_NX];
  int i;
  if (!w || !q || !qd || !alpha || !beta || !z) return MAC_STATUS_BAD_ARGUMENT;
  for (i = 0; i < MAC_NQ; ++i) {
    x[i] = q[i];
    x[MAC_NQ + i] = qd[i];
  }
  return MAC_FN(feedback_x)(w, x, alpha, beta, z);
}
/*@ } */
