/* mac runtime part: the sensor values meas (MAC_NMEAS) in groups of any size (mac_meas_start:
 * a wrist sensor's 6, force N and moment N m; an arm's joint torques tau_s, one per joint, for
 * environment[].force_from joint_torques), that lin reads after (q, qd[, xe]), checked and
 * replaced group by group by the contact model's values where non-finite or implausible.
 * Selected instead of csrc/mac_meas.inc by a law whose ControlLaw has meas_groups; fills the
 * same slots of csrc/mac_linearizing.inc.  Such a law has no step(q, qd, ...): its step reads
 * meas. */

/*@ lin_args */
  arg[a++] = w->meas;

/*@ functions */
/* w->meas = the sensor values of this tick: meas, except that a group with a non-finite value,
 * or a value outside its plausible range |v| <= mac_meas_max (a finite spike), reads the
 * contact model's values at (q, qd) instead (all of them, with meas NULL: feedback).
 * Returns the status bits of the replaced groups (NONFINITE_INPUT, IMPLAUSIBLE_INPUT). */
static int mac_read_sensors(MAC_WORK *w, const mac_real *q, const mac_real *qd, const mac_real *meas) {
  const mac_real *arg[MAC_LIN_SZ_ARG];
  mac_real *res[MAC_LIN_SZ_RES], model[MAC_NMEAS] = {0};
  int i, j, bad = 0, status = 0;
  for (j = 0; j < MAC_NMEAS_GROUPS; ++j) {
    const int i0 = mac_meas_start[j], n = mac_meas_start[j + 1] - i0;
    int finite = meas && mac_finite(meas + i0, n), ok = finite;
    for (i = i0; i < i0 + n && finite; ++i)
      ok &= meas[i] <= mac_meas_max[i] && meas[i] >= -mac_meas_max[i];
    if (meas && !finite) status |= MAC_STATUS_NONFINITE_INPUT;
    else if (meas && !ok) status |= MAC_STATUS_IMPLAUSIBLE_INPUT;
    if (!ok && !bad) {
      arg[0] = q;
      arg[1] = qd;
      res[0] = model;
      MAC_WRENCH(arg, res, MAC_CIW(w), MAC_CW(w), 0);
    }
    bad |= !ok;
    for (i = i0; i < i0 + n; ++i) w->meas[i] = ok ? meas[i] : model[i];
  }
  return status;
}

/*@ tick_sensors */
  status |= mac_read_sensors(w, q, qd, meas);

/*@ feedback_sensors */
  (void)mac_read_sensors(w, q, qd, (const mac_real *)0); /* the contact model's values */

/*@ step */
