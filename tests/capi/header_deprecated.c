/* Uses the three deprecated constructors. Compiled with -Werror it must fail, each warning naming
 * the call that replaces it; with XSQ_NO_DEPRECATION_WARNINGS defined it must compile
 * (tests/capi/CMakeLists.txt, capi.header_deprecated and capi.header_deprecated_silenced). */
#include "xsq/xsq.h"

int main(void) {
  xsq_env* env = NULL;
  int failed = 0;
  failed |= xsq_env_create_scenario(1, NULL, &env) != XSQ_OK;
  xsq_env_destroy(env);
  failed |= xsq_env_create_map_file("map.txt", NULL, &env) != XSQ_OK;
  failed |= xsq_env_create_mdp_file("x.mdp", NULL, &env) != XSQ_OK;
  return failed;
}
