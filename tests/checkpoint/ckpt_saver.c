/* The crash test's helper (check_kill_save.py): saves an agent's checkpoint to one path again and
 * again until it is killed.
 *
 *   ckpt_saver save PATH    loads PATH when it exists (else creates a double_q agent on taxi and
 *                           trains it 100 steps), then forever: 100 more steps of its run, save to
 *                           PATH, print the step count of what was saved
 *   ckpt_saver check PATH   loads PATH and prints its step count; exit 1 with the error when it
 *                           does not load */
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "xsq/xsq.h"

static int failed(const char* what) {
  fprintf(stderr, "ckpt_saver: %s: %s\n", what, xsq_last_error());
  return 1;
}

int main(int argc, char** argv) {
  if (argc != 3 || (strcmp(argv[1], "save") != 0 && strcmp(argv[1], "check") != 0)) {
    fprintf(stderr, "usage: ckpt_saver save|check PATH\n");
    return 2;
  }
  const char* path = argv[2];
  xsq_env* env = NULL;
  if (xsq_env_create("taxi", NULL, &env) != XSQ_OK) return failed("taxi");
  xsq_agent* agent = NULL;
  int64_t steps = 0;
  if (strcmp(argv[1], "check") == 0) {
    if (xsq_agent_load(path, env, &agent) != XSQ_OK) return failed("load");
    xsq_agent_steps(agent, &steps);
    printf("%lld\n", (long long)steps);
    xsq_agent_destroy(agent);
    xsq_env_destroy(env);
    return 0;
  }
  if (access(path, F_OK) == 0) {
    if (xsq_agent_load(path, env, &agent) != XSQ_OK) return failed("load");
  } else {
    xsq_config* o = NULL;
    xsq_config_create(&o);
    xsq_config_set_i64(o, "train.steps", 100);
    xsq_config_set_i64(o, "train.eval_every", 0);
    if (xsq_agent_create("double_q", env, NULL, &agent) != XSQ_OK) return failed("create");
    if (xsq_agent_train(agent, env, o, NULL, NULL) != XSQ_OK) return failed("train");
    xsq_config_destroy(o);
  }
  for (;;) {
    if (xsq_agent_train_resume(agent, env, 100, NULL, NULL, 0, NULL) != XSQ_OK)
      return failed("train_resume");
    if (xsq_agent_save(agent, path) != XSQ_OK) return failed("save");
    xsq_agent_steps(agent, &steps);
    printf("%lld\n", (long long)steps);
    fflush(stdout);
  }
}
