// The public headers compile as C++ (extern "C" linkage, no C-only constructs).
#include "xsq/plugin.h"
#include "xsq/registry.h"
#include "xsq/xsq.h"

int main() {
  xsq_config* c = nullptr;
  const xsq_status st = xsq_config_create(&c);
  xsq_config_destroy(c);
  return (st == XSQ_OK && xsq_version_number() == XSQ_VERSION_NUMBER) ? 0 : 1;
}
