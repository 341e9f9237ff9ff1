/* mac runtime part of leader_follower (001, eq. 24-31): the channel hand-off.  The leader's
 * channels run first (pass 0, their references rows mac_ref_row of ref), then the follower's
 * (pass 1), whose target is the leader's measured output plus the offset mac_offset, its rate
 * the leader's output rate and its acceleration the leader's v (mac_follow: per channel -1 on
 * the leader's, -2 on a follower's force output, else the leader channel it follows); the
 * optimal coordinator's gains (mac_co_k) act on [e, e'] as the LQ corrector's on the leader.
 * Fills slots of csrc/mac_linearizing.inc (mac.laws.protocol.Law.runtime). */

/*@ tick_locals */
  mac_real Kc[MAC_RSUM], vtot[MAC_NY], rr[MAC_RMAX + 1];
  int pass;

/*@ tick_channels */
  /* leader/follower: the leader's channels first (pass 0, their references from ref), then
   * the follower's (pass 1), whose target is the leader's measured output plus the offset,
   * its rate the leader's output rate and its acceleration the leader's v, so that the
   * relative error e obeys e'' = v_b - v_a (001, eq. 28-29); the coordinator's gains act on
   * [e, e'] as the LQ corrector's on the leader (eq. 30-31) */
  mac_table_gain(t, mac_co_k, MAC_CO_N, (mac_real)MAC_CO_T, (mac_real)MAC_CO_TW, (mac_real)MAC_CO_INVL, Kc);
#define MAC_REF(j) rr[j]
  for (pass = 0; pass < 2; ++pass)

/*@ channel_reference */
    const int lead = mac_follow[i];
    const mac_real *Kr = lead != -1 ? Kc : K;
    if ((lead != -1) != pass) continue;
    if (lead >= 0) {
      rr[0] = w->z[2 * lead] + mac_offset[i];
      rr[1] = w->z[2 * lead + 1];
      rr[2] = vtot[lead];
    } else if (lead == -2) { /* a follower's force output: a constant target (Fig. 3 loop 2) */
      rr[0] = mac_offset[i];
      rr[1] = rr[2] = 0;
    } else {
      for (j = 0; j <= r; ++j) rr[j] = ref[j][mac_ref_row[i]];
    }

/*@ channel_v */
    vtot[i] = v - lq;
