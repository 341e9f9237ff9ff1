/* mac runtime part of a direct law that depends on the time (002 with a moving surface
 * Phi(p, t) = 0; mac.laws.base.DirectLaw.t): the generated MAC_LAW takes the tick's t of
 * step_x as its fifth input.  The sensor checks are csrc/mac_direct.inc's (its slot direct_meas). */
/*@ direct_meas */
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
  arg[4] = &t; /* the time, s: the surface's motion Phi(p, t) */
