/* mac runtime part: integral action on the force outputs (controller.force_integral): the
 * persistent error integrals w->xi (MAC_NFI, N s) and the gains of one degree up on
 * [int(e), e, e'].  Selected by a law whose ControlLaw has integral_rows (hybrid,
 * leader_follower with contact); fills slots of csrc/mac_linearizing.inc. */

/*@ init */
  for (i = 0; i < MAC_NFI; ++i) w->xi[i] = 0;

/*@ tick_locals */
  mac_real efi[MAC_NFI] = {0}; /* this tick's force errors, for the integrals */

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
  /* the force integrals of a fresh tick: forward Euler over the period, in contact and in
   * approach alike (the error is continuous across the switch, in N), held while a torque is
   * clipped (no windup) and on a tick whose sensors were replaced (a reading that was not
   * measured, non-finite or implausible, enters no integral); never non-finite */
  for (j = 0; j < MAC_NFI; ++j) {
    mac_real x = w->xi[j] + (mac_real)MAC_PERIOD * efi[j];
    if (!(status & (MAC_STATUS_SATURATED | MAC_STATUS_NONFINITE_INPUT | MAC_STATUS_IMPLAUSIBLE_INPUT)) &&
        mac_finite(&x, 1))
      w->xi[j] = x;
  }
