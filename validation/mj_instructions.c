/* Instruction counts of MuJoCo's mj_inverse and mj_step on the generated MJCF, the noise-free
 * complement of `upsps-twin bench` (docs/performance.md). Built and run by
 * scripts/instructions.sh under valgrind --tool=callgrind --toggle-collect='workload_*', so only
 * the loops below are counted. The state is validation/mj_bench.py's: the "assembled" keyframe,
 * ctrl = the four forces that hold it still (passed on the command line).
 *
 *   mj_instructions MODEL.xml inverse|rk4|implicitfast N TAU0 TAU1 TAU2 TAU3
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

__attribute__((noinline)) void workload_inverse(const mjModel* m, mjData* d, long n) {
  for (long i = 0; i < n; i++) mj_inverse(m, d);
}

__attribute__((noinline)) void workload_step(const mjModel* m, mjData* d, long n) {
  for (long i = 0; i < n; i++) mj_step(m, d);
}

int main(int argc, char** argv) {
  if (argc != 8) {
    fprintf(stderr, "usage: %s MODEL.xml inverse|rk4|implicitfast N TAU0 TAU1 TAU2 TAU3\n", argv[0]);
    return 2;
  }
  char err[1000] = "";
  mjModel* m = mj_loadXML(argv[1], NULL, err, sizeof err);
  if (!m) {
    fprintf(stderr, "%s: %s\n", argv[1], err);
    return 1;
  }
  mjData* d = mj_makeData(m);
  int key = mj_name2id(m, mjOBJ_KEY, "assembled");
  if (key < 0) {
    fprintf(stderr, "%s: no keyframe \"assembled\"\n", argv[1]);
    return 1;
  }
  mj_resetDataKeyframe(m, d, key);
  const char* motors[4] = {"central_motor", "leg1_motor", "leg2_motor", "leg3_motor"};
  for (int k = 0; k < 4; k++) {
    int a = mj_name2id(m, mjOBJ_ACTUATOR, motors[k]);
    if (a < 0) {
      fprintf(stderr, "%s: no actuator %s\n", argv[1], motors[k]);
      return 1;
    }
    d->ctrl[a] = atof(argv[4 + k]);
  }
  long n = atol(argv[3]);
  mj_forward(m, d);
  if (strcmp(argv[2], "inverse") == 0) {
    workload_inverse(m, d, n);
  } else if (strcmp(argv[2], "rk4") == 0 || strcmp(argv[2], "implicitfast") == 0) {
    m->opt.integrator = strcmp(argv[2], "rk4") == 0 ? mjINT_RK4 : mjINT_IMPLICITFAST;
    workload_step(m, d, n);
  } else {
    fprintf(stderr, "unknown mode %s\n", argv[2]);
    return 2;
  }
  printf("%s %ld calls, z = %.9f\n", argv[2], n, d->qpos[0]);
  mj_deleteData(d);
  mj_deleteModel(m);
  return 0;
}
