// The public headers compile as C++ (extern "C" linkage, no C-only constructs), the plugin
// author's and the experimental tier's included.
#define XSQ_EXPERIMENTAL_API
#include "xsq/experimental.h"
#include "xsq/pair.h"
#include "xsq/plugin.h"
#include "xsq/registry.h"
#include "xsq/sys/plugin.h"
#include "xsq/xsq.h"

#include <type_traits>

static_assert(std::is_same<decltype(&xsq_plugin_entry), xsq_plugin_entry_fn>::value,
              "the entry has the type of xsq_plugin_entry_fn");

int main() {
  xsq_config* c = nullptr;
  const xsq_status st = xsq_config_create(&c);
  xsq_config_destroy(c);
  const double curve[] = {1.0, 3.0, 2.0};
  size_t index = 9;
  if (xsq_experimental_first_stable_maximum(curve, 3, 10, 0, nullptr, &index, nullptr) != XSQ_OK ||
      index != 1)
    return 1;
  return (st == XSQ_OK && xsq_version_number() == XSQ_VERSION_NUMBER) ? 0 : 1;
}
