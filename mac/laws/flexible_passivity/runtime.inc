/* mac runtime part of flexible_passivity (004's passivity-based law, a direct law): it reads no
 * sensor (MAC_NMEAS 0: the spring torques are state), so meas may be null and no sensor value
 * is checked; the slots are csrc/mac_direct.inc's. */
/*@ direct_entry */
  mac_real un[MAC_NU], sn[MAC_NS], cond = 1;
  int i, status = MAC_STATUS_OK;
  (void)meas; /* no sensor values */
  if (!w || !x || !ref || !u) return MAC_STATUS_BAD_ARGUMENT;
/*@ direct_meas */
  arg[0] = x;
  arg[1] = ref;
  arg[2] = 0; /* meas: none */
/*@ direct_feedback */
/* The state is x = [q, qd, theta, theta_d], not (q, qd): feedback(q, qd) cannot give z (it
 * needs the motor angles); it zeroes alpha, beta and z and returns BAD_ARGUMENT | NOT_AFFINE.
 * Use feedback_x. */
int MAC_FN(feedback)(MAC_WORK *w, const mac_real *q, const mac_real *qd, mac_real *alpha, mac_real *beta,
                     mac_real *z) {
  int i;
  (void)w;
  (void)q;
  (void)qd;
  if (alpha) for (i = 0; i < MAC_NU; ++i) alpha[i] = 0;
  if (beta) for (i = 0; i < MAC_NU * MAC_NY; ++i) beta[i] = 0;
  if (z) for (i = 0; i < MAC_NZ; ++i) z[i] = 0;
  return MAC_STATUS_BAD_ARGUMENT | MAC_STATUS_NOT_AFFINE;
}
