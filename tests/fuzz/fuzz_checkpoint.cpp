// libFuzzer target: the agent checkpoint loader (decode_checkpoint, checkpoint.hpp). The first
// input byte is a control byte: bit 0 set replaces the last 8 bytes by the right FNV-1a 64 of what
// precedes them, so that the fuzzer reaches the field checks behind the checksum; bit 1 set loads
// for a grid world instead of slippery frozenlake (the environment check). The rest is the file.
// Either the agent is recreated, then acts and resumes its training run (if it has one) for a few
// steps without error, or the input is refused with an xsq::Error (never another exception, a
// crash, a hang or an allocation the format's limits do not allow). The seed corpus
// (corpus/checkpoint) holds checkpoints of several algorithms for slippery frozenlake, written by
// Agent.save with the inverse_distance plugin, whose values this target's similarity reproduces.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>

#include "xsq/core/checkpoint.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/error.hpp"
#include "xsq/core/hash.hpp"

namespace {

// 1 / (1 + ||x(s) - x(u)|| + ||m(a) - m(b)||), named as the shipped plugin.
class InverseDistance final : public xsq::Similarity {
 public:
  std::string name() const override { return "inverse_distance"; }
  void evaluate(const xsq::PairView& p, const xsq::PairView* batch, size_t n,
                double* out) const override {
    for (size_t i = 0; i < n; ++i) {
      double ds = 0.0, da = 0.0;
      for (size_t k = 0; k < p.state_len; ++k)
        ds += (p.state[k] - batch[i].state[k]) * (p.state[k] - batch[i].state[k]);
      for (size_t k = 0; k < p.action_len; ++k)
        da += (p.action[k] - batch[i].action[k]) * (p.action[k] - batch[i].action[k]);
      out[i] = 1.0 / (1.0 + std::sqrt(ds) + std::sqrt(da));
    }
  }
};

xsq::Environment& environment(bool grid) {
  static const std::unique_ptr<xsq::Environment> lake =
      xsq::make_environment("frozenlake", xsq::Config());
  static const std::unique_ptr<xsq::Environment> world =
      xsq::make_environment("grid", xsq::Config());
  return grid ? *world : *lake;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  std::string bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  if ((data[0] & 1) != 0 && bytes.size() >= 8) {
    const uint64_t h = xsq::fnv1a64(bytes.substr(0, bytes.size() - 8));
    for (size_t i = 0; i < 8; ++i)
      bytes[bytes.size() - 8 + i] = static_cast<char>((h >> (8 * i)) & 0xffu);
  }
  xsq::Environment& env = environment((data[0] & 2) != 0);
  const xsq::SimilarityFactory factory = [](const std::string& name, const std::string&) {
    if (name != "inverse_distance")
      xsq::fail(xsq::ErrorCode::UnknownName, "unknown similarity function '" + name + "'");
    return std::make_shared<InverseDistance>();
  };
  xsq::LoadedCheckpoint c;
  try {
    c = xsq::decode_checkpoint(bytes, "checkpoint '<fuzz>'", env, factory);
  } catch (const xsq::Error&) {
    return 0;
  }
  // A recreated agent works: it acts, and its run resumes (a refused resume would be a loader
  // that let a bad field through).
  xsq::Rng rng(1);
  (void)c.agent->act(0, rng);
  if (c.extras.session) {
    c.extras.session->options.eval_every = 0;  // a valid 10^6 test episodes a step is slow only
    try {
      (void)xsq::train_resume(*c.agent, env, *c.extras.session, 64);
    } catch (const xsq::Error& e) {
      // A configuration that is valid but cannot evaluate (eval_episodes is checked) is not a
      // loader fault; anything else is.
      if (e.code() != xsq::ErrorCode::Numeric) std::abort();
    }
  }
  return 0;
}
