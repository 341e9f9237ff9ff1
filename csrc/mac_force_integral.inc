/* mac runtime part: integral action on the force outputs (controller.force_integral) or on
 * every output (controller.lq.integral): the persistent error integrals w->xi (MAC_NFI; N s,
 * m s, rad s) and the gains of one degree up on [int(e), e, ..., e^(r-1)], the pole
 * placement's and the LQ corrector's alike (one Riccati solution on that chain).  Selected by
 * a law whose ControlLaw has integral_rows; fills slots of csrc/mac_linearizing.inc. */

/*@ init */
  for (i = 0; i < MAC_NFI; ++i) w->xi[i] = 0;

/*@ tick_locals */
  mac_real efi[MAC_NFI] = {0}; /* this tick's errors (wrapped angles), for the integrals */

/*@ channel_integral */
    /* integral action: the gains of one degree up on [int(e), e, ..] */
    const int fi = mac_fi[i];
    int kc = col;
    if (fi >= 0) {
      v -= mac_k[kc] * w->xi[fi];
      lq += Kr[kc] * w->xi[fi];
      ++kc;
    }

/*@ channel_error */
      if (j == 0 && fi >= 0) efi[fi] = e;

/*@ tick_commit */
  /* the integrals of a fresh tick: forward Euler over the period (a force's in contact and
   * in approach alike: the error is continuous across the switch, in N), held while a torque
   * is clipped (no windup) and on a tick whose sensors were replaced (a reading that was not
   * measured, non-finite or implausible, enters no integral); a held tick returns before
   * this (mac_hold): never non-finite */
  for (j = 0; j < MAC_NFI; ++j) {
    mac_real x = w->xi[j] + (mac_real)MAC_PERIOD * efi[j];
    if (!(status & (MAC_STATUS_SATURATED | MAC_STATUS_NONFINITE_INPUT | MAC_STATUS_IMPLAUSIBLE_INPUT)) &&
        mac_finite(&x, 1))
      w->xi[j] = x;
  }
