// Synchronised batch normalisation (two-pass statistics over all ranks).
#include "engine/model/batch_norm.hpp"

namespace td::engine::model {

namespace {
BatchStatsReducer& reducer() {
  static BatchStatsReducer r;
  return r;
}
}  // namespace

void setBatchStatsReducer(BatchStatsReducer r) { reducer() = std::move(r); }
bool batchStatsSynchronised() { return static_cast<bool>(reducer()); }

torch::Tensor batchNorm(torch::nn::BatchNorm2dImpl& bn, const torch::Tensor& x) {
  const auto& sum = reducer();
  if (!sum || !bn.is_training()) return bn.forward(x);
  TORCH_CHECK(x.dim() == 4, "batchNorm expects [B, C, H, W], got ", x.sizes());
  const int64_t C = x.size(1);
  const std::vector<int64_t> dims = {0, 2, 3};
  const auto view = std::vector<int64_t>{1, C, 1, 1};
  // Pass 1: the global mean (the element count rides along; it has no gradient).
  auto s1 = sum(torch::cat({x.sum(dims), torch::full({1}, double(x.numel() / C), x.options())}));
  const double n = s1[C].item<double>();
  TORCH_CHECK(n > 1, "batch norm over ", n, " values per channel (need > 1)");
  auto mean = s1.narrow(0, 0, C) / n;
  auto xc = x - mean.view(view);
  // Pass 2: the global biased variance, from the centred values (as accurate as a local two-pass).
  auto var = sum(xc.pow(2).sum(dims)) / n;
  const double eps = bn.options.eps();
  auto y = xc * torch::rsqrt(var + eps).view(view);
  if (bn.options.affine()) y = y * bn.weight.view(view) + bn.bias.view(view);
  if (bn.options.track_running_stats()) {
    torch::NoGradGuard ng;
    bn.num_batches_tracked.add_(1);
    const double m = bn.options.momentum().has_value()
                         ? *bn.options.momentum()
                         : 1.0 / double(bn.num_batches_tracked.item<int64_t>());  // cumulative average
    bn.running_mean.mul_(1 - m).add_(mean.detach(), m);
    bn.running_var.mul_(1 - m).add_(var.detach() * (n / (n - 1)), m);
  }
  return y;
}

}  // namespace td::engine::model
