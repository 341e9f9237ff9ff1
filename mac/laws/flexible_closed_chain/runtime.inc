/* mac runtime part of flexible_closed_chain: the conditioning of the systems lin and u solve in
 * closed form (each arm's Jacobian, the grasp maps; ControlLaw.solve_cond), lin's last result
 * w->lcond.  The tick's conditioning is the least of it and A's; below the singular threshold
 * the tick is flagged SINGULAR (the torque is the law's all the same: not damped).  Fills slots
 * of csrc/mac_linearizing.inc (mac.laws.protocol.Law.runtime). */

/*@ lin_results */
  res[k++] = &w->lcond; /* the conditioning of the systems lin and u solve in closed form */

/*@ factor_more */
  /* the law's own closed-form solves (a flexible chain's arm Jacobians): flagged, not damped */
  if (!(w->lcond >= w->cond)) w->cond = w->lcond;
  if (!(w->lcond >= (mac_real)MAC_SINGULAR_THRESHOLD)) singular = 1;
