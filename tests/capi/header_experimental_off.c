/* Must not compile: xsq/experimental.h without XSQ_EXPERIMENTAL_API is an #error that names the
 * macro (tests/capi/CMakeLists.txt, capi.header_experimental_opt_in). */
#include "xsq/experimental.h"

int main(void) {
  return 0;
}
