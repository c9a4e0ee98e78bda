/* The closed loop entirely in C: a generated controller struct against the generated plant.
 *
 * Build against a package generated with `flexjoint-gen generate ROBOT.toml --c -o DIR`:
 *
 *   cd DIR/ROBOT/c && make -j2
 *   cc -O1 -DROBOT=single_link -DROBOT_UP=SINGLE_LINK -I. examples/closed_loop.c -L. -lsingle_link \
 *      -Wl,-rpath,. -lm -o closed_loop
 *   ./closed_loop 2000 10 1.0 0   # samples, RK4 substeps per sample, regulation target [rad],
 *                                 # controller kind (0 adaptive, ..., ROBOT_controller_kind in the header)
 *
 * Every Ts (the controller's own setting) it reads the state, calls ROBOT_controller_step
 * (one sample of the chosen controller), holds tau and integrates the plant
 * eqs 1-2 with classical RK4.  It prints one line per sample: k, then tau.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define STR_(a) #a
#define STR(a) STR_(a)
#include STR(CAT(ROBOT, _controller.h))

#define N CAT(ROBOT_UP, _N_JOINTS)
#define NP CAT(ROBOT_UP, _N_BASE)
#define PLANT CAT(ROBOT, _plant)

static double P[NP], K[N], DM[N], BM[N];

/* x' = plant(x, tau) through the CasADi C API (work arrays on the stack, no heap). */
static void plant(const double *x, const double *tau, double *dx) {
  const casadi_real *arg[6] = {x, tau, P, K, DM, BM};
  casadi_real *res[1] = {dx};
  casadi_int iw[CAT(PLANT, _SZ_IW) + 1];
  casadi_real w[CAT(PLANT, _SZ_W) + 1];
  PLANT(arg, res, iw, w, 0);
}

static void rk4(double *x, const double *tau, double h) {
  double k1[4 * N], k2[4 * N], k3[4 * N], k4[4 * N], tmp[4 * N];
  plant(x, tau, k1);
  for (int i = 0; i < 4 * N; i++) tmp[i] = x[i] + h / 2 * k1[i];
  plant(tmp, tau, k2);
  for (int i = 0; i < 4 * N; i++) tmp[i] = x[i] + h / 2 * k2[i];
  plant(tmp, tau, k3);
  for (int i = 0; i < 4 * N; i++) tmp[i] = x[i] + h * k3[i];
  plant(tmp, tau, k4);
  for (int i = 0; i < 4 * N; i++) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}

int main(int argc, char **argv) {
  int samples = argc > 1 ? atoi(argv[1]) : 1000, substeps = argc > 2 ? atoi(argv[2]) : 10;
  double target = argc > 3 ? atof(argv[3]) : 1.0;
  int kind = argc > 4 ? atoi(argv[4]) : 0; /* the index of the controller kind (0: adaptive) */
  CAT(ROBOT, _controller_t) ctl;
  CAT(ROBOT, _controller_init_kind)(&ctl, (CAT(ROBOT, _controller_kind))kind);
  CAT(ROBOT, _plant_parameters)(P, K, DM, BM);
  double ts = CAT(ROBOT, _controller_Ts)(&ctl);
  double x[4 * N] = {0}, ref[5 * N] = {0}, tau[N];
  for (int j = 0; j < N; j++) ref[j] = target; /* q_d = target, its derivatives 0 */
  for (int k = 0; k < samples; k++) {
    if (CAT(ROBOT, _controller_step)(&ctl, x, ref, tau) != 0) return 1;
    printf("%d", k);
    for (int j = 0; j < N; j++) printf(" %.17g", tau[j]);
    printf("\n");
    for (int s = 0; s < substeps; s++) rk4(x, tau, ts / substeps);
  }
  return 0;
}
