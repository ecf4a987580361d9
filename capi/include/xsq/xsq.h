/* libxsq: similarity-based tabular reinforcement learning. The umbrella header of the C ABI.
 *
 * Conventions, for every function:
 * - Fallible calls return xsq_status (XSQ_OK = 0). On failure xsq_last_error() holds a message that
 *   names the function and the argument, key, file/line or plugin at fault.
 * - Handles are opaque. xsq_X_create(..., xsq_X** out) gives the caller a handle it owns;
 *   xsq_X_destroy(NULL) is a no-op. Out-pointers are written only on success.
 * - Arrays crossing the ABI are caller-allocated with their length; a length query passes NULL, 0.
 * - No exception, abort or exit crosses the ABI.
 *
 * Thread safety: distinct handles may be used concurrently from different threads; one handle is
 * used by one thread at a time; a scanned plugin registry is read-only and may be shared; the last
 * error is per thread. Exceptions: a similarity instance may be evaluated from several threads at
 * once, and agents created with one (xsq_agent_create_with_similarity) share it, so a callback
 * similarity's callbacks may then run concurrently (registry.h). Callbacks run on the thread that
 * called into libxsq, which starts no threads of its own. */
#ifndef XSQ_XSQ_H
#define XSQ_XSQ_H

#include "xsq/agent.h"
#include "xsq/common.h"
#include "xsq/config.h"
#include "xsq/env.h"
#include "xsq/registry.h"

#endif
