/* mac runtime part of leader_follower with follower: plan (001 Fig. 3): each follower
 * channel's target is the leader channel's reference row (mac_ref_row of the leader channel
 * mac_follow[i]) plus the offset mac_offset, its rate and acceleration the reference's, so
 * its PD acts on its own tracking error e_b = y_b - y_d - d.  Loop 1, the optimal
 * coordinator (mac_co_k), acts on the measured relative error e_rel = y_b - y_a - d; loop 3,
 * the follower's own optimal error corrector (mac_c3_k, zeros when off), on e_b.  A
 * follower's force output (mac_follow -2) has the constant target of its offset, with loop
 * 3's gains when loop 3 is on, else loop 1's (Fig. 3 loop 2).  Fills slots of
 * csrc/mac_linearizing.inc (mac.laws.protocol.Law.runtime). */

/*@ tick_locals */
  mac_real Kc[MAC_RSUM], rr[MAC_RMAX + 1];
#if MAC_C3_ON
  mac_real K3[MAC_RSUM];
#else
  const mac_real K3[MAC_RSUM] = {0}; /* loop 3 off: no gain, no table to read each tick */
#endif

/*@ tick_channels */
  /* follower: plan: every channel's reference from ref (the follower's: its leader channel's
   * row plus the offset); loop 1 on e_rel, loop 3 on e_b (001 Fig. 3, eq. 28-31) */
  mac_table_gain(t, mac_co_k, MAC_CO_N, (mac_real)MAC_CO_T, (mac_real)MAC_CO_TW, (mac_real)MAC_CO_INVL, Kc);
#if MAC_C3_ON
  mac_table_gain(t, mac_c3_k, MAC_C3_N, (mac_real)MAC_C3_T, (mac_real)MAC_C3_TW, (mac_real)MAC_C3_INVL, K3);
#endif
#define MAC_REF(j) rr[j]

/*@ channel_reference */
    const int lead = mac_follow[i];
    const mac_real *Kr = lead == -1 ? K : (lead >= 0 || MAC_C3_ON ? K3 : Kc);
    mac_real co = 0;
    if (lead >= 0) {
      const int row = mac_ref_row[lead];
      mac_real e0 = w->z[off] - w->z[2 * lead] - mac_offset[i];
      if (mac_angle[i]) e0 = mac_wrap(e0);
      for (j = 0; j <= r; ++j) rr[j] = ref[j][row];
      rr[0] += mac_offset[i];
      /* loop 1: the coordinator on the measured relative error [e_rel, e_rel'] (eq. 30-31) */
      co = Kc[0] * e0 + Kc[1] * (w->z[off + 1] - w->z[2 * lead + 1]);
    } else if (lead == -2) { /* a follower's force output: a constant target (Fig. 3 loop 2) */
      rr[0] = mac_offset[i];
      rr[1] = rr[2] = 0;
    } else {
      for (j = 0; j <= r; ++j) rr[j] = ref[j][mac_ref_row[i]];
    }

/*@ channel_v */
    lq += co;
