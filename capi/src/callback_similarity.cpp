// Similarity functions from the caller's callbacks (xsq_similarity_create_callback,
// xsq/registry.h): a CheckedSimilarity over an evaluate callback, an optional radius callback and
// the caller's user pointer, so that its values go through the same checks as a plugin's and the
// contract check sees its raw values.
#include <cstdio>
#include <memory>
#include <string>
#include <utility>

#include "capi_internal.hpp"
#include "registry_internal.hpp"
#include "xsq/core/plugins/checked_similarity.hpp"

namespace {

using xsq::ErrorCode;
using xsq::fail;

using xsq::capi::clear_callback_error;

// The failing callback's message, or a placeholder when it gave none.
std::string callback_reason() {
  std::string m = xsq::capi::take_callback_error();
  return m.empty() ? "the callback gave no reason" : m;
}

constexpr size_t kMaxName = 64;

std::string format_delta(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

class CallbackSimilarity final : public xsq::plugins::CheckedSimilarity {
 public:
  // Takes `user`: destroy(user) runs when this instance is freed.
  CallbackSimilarity(std::string name, xsq_similarity_evaluate_fn evaluate,
                     xsq_similarity_radius_fn radius, void* user, xsq_user_destroy_fn destroy)
      : name_(std::move(name)),
        evaluate_(evaluate),
        radius_(radius),
        user_(user),
        destroy_(destroy) {}
  ~CallbackSimilarity() override {
    if (destroy_ != nullptr) destroy_(user_);
  }
  CallbackSimilarity(const CallbackSimilarity&) = delete;
  CallbackSimilarity& operator=(const CallbackSimilarity&) = delete;

  // Asks the radius callback once whether there is a bound (as the host asks a plugin).
  void query_radius() {
    if (radius_ == nullptr) return;
    double r = 0.0;
    has_radius_ = radius_raw(0.5, &r) > 0;
  }

  std::string name() const override { return name_; }
  std::string label() const override { return "similarity callback '" + name_ + "'"; }

  void evaluate_raw(const xsq::PairView& p, const xsq::PairView* batch, size_t n,
                    double* out) const override {
    if (n == 0) return;
    static_assert(sizeof(xsq_pair) == sizeof(xsq::PairView), "one layout");
    clear_callback_error();
    const int rc = evaluate_(user_, reinterpret_cast<const xsq_pair*>(&p),
                             reinterpret_cast<const xsq_pair*>(batch), n, out);
    if (rc != 0)
      fail(ErrorCode::Callback, label() + ": evaluate returned " + std::to_string(rc) +
                                    " for p = " + describe(p) + " and a batch of " +
                                    std::to_string(n) + " (first q = " + describe(batch[0]) +
                                    "): " + callback_reason());
  }

 protected:
  int radius_raw(double delta, double* out) const override {
    clear_callback_error();
    const int rc = radius_(user_, delta, out);
    if (rc < 0)
      fail(ErrorCode::Callback, label() + ": radius returned " + std::to_string(rc) +
                                    " for delta " + format_delta(delta) + ": " + callback_reason());
    return rc;
  }

 private:
  std::string name_;
  xsq_similarity_evaluate_fn evaluate_;
  xsq_similarity_radius_fn radius_;
  void* user_;
  xsq_user_destroy_fn destroy_;
};

// Frees `user` unless ownership was handed on (release()).
struct UserGuard {
  void* user;
  xsq_user_destroy_fn destroy;
  ~UserGuard() {
    if (destroy != nullptr) destroy(user);
  }
  void release() { destroy = nullptr; }
};

}  // namespace

extern "C" {

XSQ_API xsq_status xsq_similarity_create_callback(const char* name,
                                                  xsq_similarity_evaluate_fn evaluate,
                                                  xsq_similarity_radius_fn radius, void* user,
                                                  xsq_user_destroy_fn destroy,
                                                  xsq_similarity** out) {
  UserGuard guard{user, destroy};
  XSQ_TRY("xsq_similarity_create_callback") {
    XSQ_CHECK_NOT_NULL(evaluate);
    XSQ_CHECK_NOT_NULL(out);
    std::string n = name != nullptr && name[0] != '\0' ? name : "callback";
    if (n.size() > kMaxName)
      fail(ErrorCode::InvalidArgument, "argument 'name' has " + std::to_string(n.size()) +
                                           " bytes, more than " + std::to_string(kMaxName));
    auto f = std::make_shared<CallbackSimilarity>(n, evaluate, radius, user, destroy);
    guard.release();  // f frees user from here on, also when the radius query below fails
    f->query_radius();
    auto s = std::make_unique<xsq_similarity>();
    s->name = f->name();
    s->similarity = std::move(f);
    *out = s.release();
    return xsq::capi::ok();
  }
  XSQ_CATCH
}

XSQ_API void xsq_similarity_set_callback_error(const char* message) {
  xsq::capi::set_callback_error(message);
}

}  // extern "C"
