/* Firmware main for the emulated board: runs <name>_step on the stored states of states.h
 * (written by the test harness) and prints status and torques through semihosting. */
#include <stdio.h>
#include "../mac_driver.h"
#include "states.h"


static WORK w;

int main(void) {
  int k, i, s;
  mac_real tau[NU_];
  FN(init)(&w);
  for (k = 0; k < MAC_STATES; ++k) {
    s = FN(step)(&w, mac_t[k], mac_q[k], mac_qd[k], mac_yd[k], mac_ydd[k], mac_yddd[k], tau);
    printf("%d", s);
    for (i = 0; i < NU_; ++i) printf(" %.9g", (double)tau[i]);
    printf("\n");
  }
  printf("done\n");
  return 0;
}
