/* Firmware main for the emulated board: runs <name>_step (or step_x) on the stored states of states.h
 * (written by the test harness) and prints status and torques through semihosting; with
 * -DMAC_TICK_COUNT the status only (mac.harness.firmware.count_calls traces every instruction,
 * and printf of a float costs thousands). */
#include <stdio.h>
#include "../mac_driver.h"
#include "states.h"


static WORK w;

int main(void) {
  int k, i, s;
  mac_real tau[NU_];
  FN(init)(&w);
  for (k = 0; k < MAC_STATES; ++k) {
#if defined(MAC_STATES_X) && defined(MAC_STATES_MEAS) /* and the sensors' values */
    s = FN(step_x)(&w, mac_t[k], mac_x[k], mac_ref[k], mac_meas[k], tau);
#elif defined(MAC_STATES_X) /* step_x: states.h stores x and the reference rows */
    s = FN(step_x)(&w, mac_t[k], mac_x[k], mac_ref[k], 0, tau);
#else
    s = FN(step)(&w, mac_t[k], mac_q[k], mac_qd[k], mac_yd[k], mac_ydd[k], mac_yddd[k], tau);
#endif
#ifdef MAC_TICK_COUNT
    (void)i;
    printf("%d\n", s);
#else
    printf("%d", s);
    for (i = 0; i < NU_; ++i) printf(" %.9g", (double)tau[i]);
    printf("\n");
#endif
  }
  printf("done\n");
  return 0;
}
