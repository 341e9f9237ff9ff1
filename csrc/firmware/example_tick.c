/* Example firmware: the controller in a timer interrupt, as a firmware team starts from.
 *
 * SysTick interrupts at the control rate (MAC_RATE_HZ, of the core clock MAC_CORE_HZ).  Its
 * handler reads the joint feedback a driver has filled (struct joint_feedback: encoder angles
 * and rates with their sample time), the setpoint of the trajectory (struct setpoint), calls
 * <name>_step_x, checks the status and writes the torques to the command a motor driver
 * reads (struct torque_command).  It measures its own length in SysTick counts (core clock
 * cycles on a chip; SysTick counts down from its reload value within one period) and keeps
 * the worst.  Here the "drivers" are main(): it fills the feedback from the stored states of
 * states.h (mac.harness.firmware.write_states_x: a closed-loop run) with interrupts masked, so
 * the handler never sees half a sample, sleeps until the tick has run, and prints the command
 * over semihosting; at the end the worst tick.  docs/firmware.md#example-firmware.
 *
 * Built by mac.harness.firmware.build_example with csrc/firmware/startup.c and mps2.ld for
 * QEMU's mps2-an386 (Cortex-M4F); tests/test_firmware.py runs it against the host build. */
#include <stdint.h>
#include <stdio.h>
#include "../mac_driver.h"
#include "states.h"

#ifndef MAC_CORE_HZ
#define MAC_CORE_HZ 25000000u /* mps2-an386's core clock (QEMU's model) */
#endif
#ifndef MAC_RATE_HZ
#define MAC_RATE_HZ 1000u
#endif

/* the controller: <name>.h's entry points and sizes under the names this file uses */
#define CONTROLLER_INIT FN(init)
#define CONTROLLER_STEP_X FN(step_x)
#define N_JOINTS NQ_
#define N_STATE NX_
#define N_TORQUES NU_
#define N_REF NREF_

/* SysTick (ARMv7-M Architecture Reference Manual, B3.3) */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_CSR_ENABLE 1u
#define SYST_CSR_TICKINT 2u
#define SYST_CSR_CLKSOURCE 4u /* the core clock */

/* what the encoder driver fills: one sample of every joint */
struct joint_feedback {
  uint32_t seq;          /* incremented with each new sample */
  mac_real t;            /* sample time, s */
  mac_real q[N_JOINTS];  /* joint angles, rad (m for a prismatic joint) */
  mac_real qd[N_JOINTS]; /* joint rates, rad/s */
  mac_real xe[N_STATE - 2 * N_JOINTS + 1]; /* the state beyond (q, qd): motor currents, angles (+1: never empty) */
};

/* what the trajectory generator gives: per output y_i, y_i', ..., y_i^(RMAX) */
struct setpoint {
  mac_real ref[N_REF];
};

/* what the motor driver reads */
struct torque_command {
  uint32_t seq;            /* the feedback sample it answers */
  int status;              /* <name>_step_x's: 0 ok, else the status bits of <name>.h */
  mac_real tau[N_TORQUES]; /* joint torques, N m (N) */
};

/* shared between the handler and the drivers: the only mutable statics, all here */
static volatile struct joint_feedback feedback;
static volatile struct setpoint setpoint;
static volatile struct torque_command command;
static WORK controller; /* the controller's work struct, touched by the handler only */
static volatile uint32_t ticks_run, worst_counts, stale_ticks;

void SysTick_Handler(void);

void SysTick_Handler(void) {
  static uint32_t last_seq; /* the handler's own: the sample it last answered */
  const uint32_t start = SYST_CVR;
  mac_real x[N_STATE], ref[N_REF], tau[N_TORQUES];
  uint32_t now, counts;
  int i, status;
  if (feedback.seq == last_seq) { /* no new sample: keep the last command */
    ++stale_ticks;
    return;
  }
  last_seq = feedback.seq;
  for (i = 0; i < N_JOINTS; ++i) {
    x[i] = feedback.q[i];
    x[N_JOINTS + i] = feedback.qd[i];
  }
  for (i = 2 * N_JOINTS; i < N_STATE; ++i) x[i] = feedback.xe[i - 2 * N_JOINTS];
  for (i = 0; i < N_REF; ++i) ref[i] = setpoint.ref[i];
  status = CONTROLLER_STEP_X(&controller, feedback.t, x, ref, 0, tau);
  /* the torques are defined on every status (held or damped where it says so); a real
   * firmware would also act on the bits here (e.g. brake on NONFINITE input) */
  for (i = 0; i < N_TORQUES; ++i) command.tau[i] = tau[i];
  command.status = status;
  command.seq = last_seq;
  now = SYST_CVR;
  counts = start >= now ? start - now : start + (SYST_RVR + 1u) - now; /* a reload in between */
  if (counts > worst_counts) worst_counts = counts;
  ++ticks_run;
}

/* the simulated drivers: the stored states of a closed-loop run, one per tick */
static void driver_fill(int k) {
  int i;
  __asm volatile("cpsid i" ::: "memory"); /* the handler sees whole samples only */
  feedback.t = mac_t[k];
  for (i = 0; i < N_JOINTS; ++i) {
    feedback.q[i] = mac_x[k][i];
    feedback.qd[i] = mac_x[k][N_JOINTS + i];
  }
  for (i = 2 * N_JOINTS; i < N_STATE; ++i) feedback.xe[i - 2 * N_JOINTS] = mac_x[k][i];
  for (i = 0; i < N_REF; ++i) setpoint.ref[i] = mac_ref[k][i];
  feedback.seq = (uint32_t)k + 1u;
  __asm volatile("cpsie i" ::: "memory");
}

int main(void) {
  int k, i;
  uint32_t done = 0;
  CONTROLLER_INIT(&controller);
  SYST_RVR = MAC_CORE_HZ / MAC_RATE_HZ - 1u;
  SYST_CVR = 0u;
  SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_TICKINT | SYST_CSR_CLKSOURCE;
  for (k = 0; k < MAC_STATES; ++k) {
    driver_fill(k);
    while (ticks_run == done) __asm volatile("wfi"); /* sleep until the tick has run */
    done = ticks_run;
    printf("%d", command.status);
    for (i = 0; i < N_TORQUES; ++i) printf(" %.9g", (double)command.tau[i]);
    printf("\n");
  }
  SYST_CSR = 0u;
  printf("worst tick %lu SysTick counts of %lu per period (%lu Hz core clock, %lu Hz rate), %lu ticks, %lu stale\n",
         (unsigned long)worst_counts, (unsigned long)(MAC_CORE_HZ / MAC_RATE_HZ), (unsigned long)MAC_CORE_HZ,
         (unsigned long)MAC_RATE_HZ, (unsigned long)ticks_run, (unsigned long)stale_ticks);
  printf("done\n");
  return 0;
}
