/* Compiled with -std=c99 -pedantic-errors: the public headers are strict C99. */
#include "xsq/plugin.h"
#include "xsq/registry.h"
#include "xsq/xsq.h"
#include "xsq/xsq.h" /* include guards */

int main(void) {
  xsq_config* c = NULL;
  xsq_status st = xsq_config_create(&c);
  xsq_config_destroy(c);
  return (st == XSQ_OK && xsq_abi_version() == XSQ_ABI_VERSION) ? 0 : 1;
}
