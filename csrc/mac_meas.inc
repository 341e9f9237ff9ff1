/* mac runtime part: the sensor values meas (MAC_NMEAS, 6 per wrist sensor: force N, moment
 * N m) that lin reads after (q, qd[, xe]), checked and replaced by the contact model's wrench
 * where non-finite or implausible.  Selected by a law whose ControlLaw has meas (hybrid,
 * leader_follower with contact); fills slots of csrc/mac_linearizing.inc.  Such a law has no
 * step(q, qd, ...): its step reads meas. */

/*@ lin_args */
  arg[a++] = w->meas;

/*@ functions */
/* w->meas = the sensor values of this tick: meas, except that a sensor with a non-finite value,
 * or a value outside its plausible range |v| <= mac_meas_max (a finite spike), reads the
 * contact model's wrench at (q, qd) instead (all of it, with meas NULL: feedback).
 * Returns the status bits of the replaced sensors (NONFINITE_INPUT, IMPLAUSIBLE_INPUT). */
static int mac_read_sensors(MAC_WORK *w, const mac_real *q, const mac_real *qd, const mac_real *meas) {
  const mac_real *arg[MAC_LIN_SZ_ARG];
  mac_real *res[MAC_LIN_SZ_RES], model[MAC_NMEAS] = {0};
  int i, j, bad = 0, status = 0;
  for (j = 0; j < MAC_NMEAS / 6; ++j) {
    int finite = meas && mac_finite(meas + 6 * j, 6), ok = finite;
    for (i = 0; i < 6 && finite; ++i)
      ok &= meas[6 * j + i] <= mac_meas_max[6 * j + i] && meas[6 * j + i] >= -mac_meas_max[6 * j + i];
    if (meas && !finite) status |= MAC_STATUS_NONFINITE_INPUT;
    else if (meas && !ok) status |= MAC_STATUS_IMPLAUSIBLE_INPUT;
    if (!ok && !bad) {
      arg[0] = q;
      arg[1] = qd;
      res[0] = model;
      MAC_WRENCH(arg, res, MAC_CIW(w), MAC_CW(w), 0);
    }
    bad |= !ok;
    for (i = 0; i < 6; ++i) w->meas[6 * j + i] = ok ? meas[6 * j + i] : model[i + 6 * j];
  }
  return status;
}

/*@ tick_sensors */
  status |= mac_read_sensors(w, q, qd, meas);

/*@ feedback_sensors */
  (void)mac_read_sensors(w, q, qd, (const mac_real *)0); /* the contact model's wrench */

/*@ step */
