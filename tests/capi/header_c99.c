/* Compiled with -std=c99 -pedantic-errors: the public headers are strict C99, each alone, all
 * together, and twice (include guards): the client's umbrella, the plugin author's header under
 * its new (xsq/sys/plugin.h) and old (xsq/plugin.h) spelling, the shared pair, and the
 * experimental tier with its opt-in macro. */
#define XSQ_EXPERIMENTAL_API
#include "xsq/experimental.h"
#include "xsq/experimental.h" /* include guards */
#include "xsq/pair.h"
#include "xsq/plugin.h"
#include "xsq/registry.h"
#include "xsq/sys/plugin.h"
#include "xsq/xsq.h"

int main(void) {
  xsq_config* c = NULL;
  xsq_status st = xsq_config_create(&c);
  const double curve[] = {1.0, 3.0, 2.0};
  double m = 0.0;
  xsq_config_destroy(c);
  if (xsq_experimental_first_stable_maximum(curve, 3, 10, 0, &m, NULL, NULL) != XSQ_OK || m != 2.0)
    return 1;
  return (st == XSQ_OK && xsq_abi_version() == XSQ_ABI_VERSION &&
          XSQ_PLUGIN_ABI_VERSION_MAJOR(XSQ_PLUGIN_ABI_VERSION) == XSQ_PLUGIN_ABI_MAJOR)
             ? 0
             : 1;
}
