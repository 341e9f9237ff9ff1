/* mac runtime part: the force outputs' contact flags (MAC_NFORCE), lin's result 1 while a force
 * output's sensor reads contact, else status NO_CONTACT (that channel tracks the model's distance
 * to the surface).  Selected by a law whose ControlLaw has contact (hybrid, leader_follower
 * with a follower's force output); fills slots of csrc/mac_linearizing.inc. */

/*@ lin_results */
  res[k++] = w->contact;

/*@ tick_status */
  for (i = 0; i < MAC_NFORCE; ++i)
    if (!(w->contact[i] > (mac_real)0.5)) status |= MAC_STATUS_NO_CONTACT;
