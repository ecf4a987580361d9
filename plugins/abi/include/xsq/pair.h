/* libxsq: the state-action pair, the one type both sides of the similarity interface share.
 *
 * A similarity function compares two pairs p = (x(s), m(a)) and q = (x(u), m(b)). Plugins receive
 * them through xsq/sys/plugin.h, clients pass them to xsq_similarity_evaluate and receive them in
 * similarity callbacks (xsq/registry.h); both headers include this one, so a client's umbrella
 * xsq/xsq.h carries the pair but none of the plugin author's declarations. The layout is part of
 * both ABIs and never changes within a major (its offsets are pinned in xsq/sys/plugin.h). */
#ifndef XSQ_PAIR_H
#define XSQ_PAIR_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* One state-action pair: the state's features x(s) and the action's features m(a). Both arrays are
 * borrowed for the duration of the call; a length may be 0 (the pointer is then ignored). */
typedef struct xsq_pair {
  const double* state;
  size_t state_len;
  const double* action;
  size_t action_len;
} xsq_pair;

#ifdef __cplusplus
}
#endif

#endif
