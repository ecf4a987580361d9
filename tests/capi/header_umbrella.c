/* xsq/xsq.h alone is the client's API: it carries the shared state-action pair (xsq/pair.h) but
 * none of the plugin author's declarations (xsq/sys/plugin.h) and not the experimental tier. This
 * file defines things of the same names as the plugin header's, which fails to compile if xsq.h
 * pulls that header in. Compiled as strict C99 and, through header_umbrella_cxx.cpp, as C++. */
#include "xsq/xsq.h"

#if defined(XSQ_SYS_PLUGIN_H) || defined(XSQ_PLUGIN_H) || defined(XSQ_PLUGIN_ENTRY_SYMBOL) || \
    defined(XSQ_PLUGIN_ABI_VERSION)
#error "xsq/xsq.h includes the plugin author's header"
#endif
#if defined(XSQ_EXPERIMENTAL_H)
#error "xsq/xsq.h includes the experimental tier"
#endif
#ifndef XSQ_PAIR_H
#error "xsq/xsq.h does not include xsq/pair.h"
#endif

/* A variable named like the plugin entry and types named like the plugin's: each conflicts with
 * a declaration of xsq/sys/plugin.h. */
static int xsq_plugin_entry = 3;
typedef int xsq_similarity_plugin;
typedef double xsq_plugin_host;

int main(void) {
  /* The format-specific constructors that no generic call covers are not deprecated: calling
   * them compiles under -Werror (a deprecated one would warn). */
  xsq_env* env = NULL;
  const int map = xsq_env_create_map_string(NULL, NULL, &env) == XSQ_ERR_NULL_ARGUMENT;
  const int mdp = xsq_env_create_mdp_string(NULL, NULL, &env) == XSQ_ERR_NULL_ARGUMENT;
  const double x[] = {1.0, 2.0};
  xsq_pair p;
  xsq_similarity_plugin three = xsq_plugin_entry;
  xsq_plugin_host none = 0.0;
  p.state = x;
  p.state_len = 2;
  p.action = NULL;
  p.action_len = 0;
  return (map && mdp && env == NULL && p.state_len == 2 && three == 3 && none == 0.0) ? 0 : 1;
}
