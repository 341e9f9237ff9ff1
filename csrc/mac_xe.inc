/* mac runtime part: the measured state beyond (q, qd), x = [q, qd, xe] (MAC_NXE values: motor
 * currents, motor angles and rates).  Selected by a law whose ControlLaw has xe (motor_voltage,
 * flexible_joint, flexible_closed_chain); fills slots of csrc/mac_linearizing.inc.  Such a law
 * has no step(q, qd, ...) nor feedback(q, qd, ...): its state is not (q, qd). */

/*@ lin_xe */
  arg[a++] = xe;

/*@ output_xe */
  arg[k++] = xe;

/*@ tick_finite */
  ok &= mac_finite(xe, MAC_NXE);

/*@ feedback_finite */
  ok &= mac_finite(xe, MAC_NXE);

/*@ step */

/*@ feedback */
