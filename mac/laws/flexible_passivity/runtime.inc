/* mac runtime part of flexible_passivity (004's passivity-based law, a direct law): it reads no
 * sensor (MAC_NMEAS 0: the spring torques are state), so meas may be null and no sensor value
 * is checked; the slots are csrc/mac_direct.inc's. */
/*@ direct_entry */
  mac_real un[MAC_NU], sn[MAC_NS], cond = 1;
  int i, status = MAC_STATUS_OK;
  (void)meas; /* no sensor values */
  if (!w || !x || !ref || !u) return MAC_STATUS_BAD_ARGUMENT;
/*@ direct_meas */
  arg[0] = x;
  arg[1] = ref;
  arg[2] = 0; /* meas: none */
