// c10d Gloo process group, the flat gradient all-reduce and a differentiable all-reduce for SyncBatchNorm.
#include "engine/train/distributed.hpp"

#include <cstdlib>

#include <torch/csrc/autograd/variable.h>

#include "engine/core/error.hpp"
#include "engine/core/log.hpp"

#ifdef TD_WITH_GLOO
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#endif

namespace td::engine::train {

namespace {
int envInt(const char* name, const char* value, int lo, int hi) {
  const std::string v = value;
  try {
    size_t used = 0;
    const long r = std::stol(v, &used);
    if (used != v.size() || r < lo || r > hi) throw std::out_of_range(v);
    return int(r);
  } catch (const std::exception&) {
    throw UsageError(std::string("environment variable ") + name + "='" + v + "' must be an integer in [" +
                     std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
}
std::string firstLine(const std::string& s) { return s.substr(0, s.find('\n')); }
}  // namespace

bool distributedOptionsFromEnvironment(DistributedOptions& out) {
  const char* world = std::getenv("WORLD_SIZE");
  if (!world || !*world) return false;
  DistributedOptions o;
  o.world = envInt("WORLD_SIZE", world, 1, 4096);
  const char* rank = std::getenv("RANK");
  if (!rank || !*rank) throw UsageError("WORLD_SIZE is set but RANK is not (torchrun-style launch needs both)");
  o.rank = envInt("RANK", rank, 0, o.world - 1);
  if (const char* a = std::getenv("MASTER_ADDR"); a && *a) o.masterAddr = a;
  if (const char* p = std::getenv("MASTER_PORT"); p && *p) o.masterPort = envInt("MASTER_PORT", p, 1, 65535);
  if (const char* t = std::getenv("TD_DIST_TIMEOUT_S"); t && *t)
    o.timeout = std::chrono::seconds(envInt("TD_DIST_TIMEOUT_S", t, 1, 86400 * 7));
  out = o;
  return true;
}

#ifdef TD_WITH_GLOO
bool distributedAvailable() { return true; }

struct Distributed::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg;

  void allreduce(torch::Tensor& t) {
    std::vector<torch::Tensor> v{t};
    pg->allreduce(v)->wait();
  }
};

namespace {
// The process group the differentiable all-reduce talks to (one per process, set by Distributed).
Distributed::Impl* g_group = nullptr;

struct AllReduceSumFn : public torch::autograd::Function<AllReduceSumFn> {
  static torch::Tensor forward(torch::autograd::AutogradContext*, const torch::Tensor& x) {
    auto y = x.detach().clone().contiguous();
    g_group->allreduce(y);
    return y;
  }
  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext*,
                                               torch::autograd::tensor_list grads) {
    auto g = grads[0].contiguous().clone();
    g_group->allreduce(g);
    return {g};
  }
};
}  // namespace

Distributed::Distributed(const DistributedOptions& opt)
    : m(std::make_unique<Impl>()), m_rank(opt.rank), m_world(opt.world) {
  if (opt.world < 1 || opt.rank < 0 || opt.rank >= opt.world)
    throw UsageError("distributed: rank " + std::to_string(opt.rank) + " of world " + std::to_string(opt.world));
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<uint16_t>(opt.masterPort);
    so.isServer = opt.rank == 0;
    so.numWorkers = static_cast<size_t>(opt.world);
    so.waitWorkers = true;
    so.timeout = opt.timeout;
    m->store = c10::make_intrusive<c10d::TCPStore>(opt.masterAddr, so);
    auto po = c10d::ProcessGroupGloo::Options::create(opt.timeout);
    // Loopback runs stay on lo; across machines Gloo uses GLOO_SOCKET_IFNAME or the host's address.
    const bool loopback = opt.masterAddr == "localhost" || opt.masterAddr.rfind("127.", 0) == 0;
    if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname && *ifname)
      po->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    else if (loopback)
      po->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    else
      po->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    po->threads = 1;
    m->pg = c10::make_intrusive<c10d::ProcessGroupGloo>(m->store, opt.rank, opt.world, po);
  } catch (const c10::Error& e) {
    throw Error("distributed rendezvous at " + opt.masterAddr + ":" + std::to_string(opt.masterPort) + " (rank " +
                std::to_string(opt.rank) + " of " + std::to_string(opt.world) +
                ") failed: " + firstLine(e.what_without_backtrace()));
  } catch (const std::exception& e) {
    throw Error("distributed rendezvous at " + opt.masterAddr + ":" + std::to_string(opt.masterPort) +
                " failed: " + firstLine(e.what()));
  }
  g_group = m.get();
  TD_INFO("distributed: rank " << m_rank << " of " << m_world << " joined via " << opt.masterAddr << ":"
                               << opt.masterPort << " (Gloo)");
}

Distributed::~Distributed() {
  if (g_group == m.get()) g_group = nullptr;
}

void Distributed::averageGradients(const std::vector<torch::Tensor>& params, std::vector<double>& scalars) {
  torch::NoGradGuard ng;
  std::vector<torch::Tensor> parts;
  parts.reserve(params.size() + 1);
  TORCH_CHECK(!params.empty(), "averageGradients: no parameters");
  for (const auto& p : params) {
    const auto& g = p.grad();
    parts.push_back(g.defined() ? g.reshape(-1) : torch::zeros({p.numel()}, p.options()));
  }
  if (!scalars.empty()) parts.push_back(torch::tensor(scalars, torch::kFloat64).to(params[0].scalar_type()));
  auto flat = torch::cat(parts);
  m->allreduce(flat);
  flat.div_(double(m_world));
  int64_t off = 0;
  for (const auto& p : params) {  // Tensor handles: writing the grad through a const one is fine
    const int64_t n = p.numel();
    auto chunk = flat.narrow(0, off, n).view(p.sizes());
    if (p.grad().defined()) p.mutable_grad().copy_(chunk);
    else p.mutable_grad() = chunk.clone();
    off += n;
  }
  for (size_t i = 0; i < scalars.size(); ++i) scalars[i] = flat[off + int64_t(i)].item<double>();
}

double Distributed::sum(double v) {
  auto t = torch::tensor({v}, torch::kFloat64);
  m->allreduce(t);
  return t.item<double>();
}

torch::Tensor Distributed::allReduceSum(const torch::Tensor& t) { return AllReduceSumFn::apply(t); }

void Distributed::broadcast(const std::vector<torch::Tensor>& tensors) {
  torch::NoGradGuard ng;
  for (const auto& t : tensors) {
    std::vector<torch::Tensor> v{t.contiguous()};
    m->pg->broadcast(v)->wait();
    if (!t.is_contiguous()) t.copy_(v[0]);
    // Gloo wrote into the memory behind autograd's back: bump the version counter, as an in-place op
    // would, so whoever cached this tensor's contents (the inference packed weights) sees the write.
    else torch::autograd::impl::bump_version(t);
  }
}

void Distributed::barrier() { m->pg->barrier()->wait(); }

#else  // LibTorch without Gloo headers

bool distributedAvailable() { return false; }
struct Distributed::Impl {};
Distributed::Distributed(const DistributedOptions&) {
  throw Error("this build has no c10d/Gloo (Gloo headers were not found at configure time; install "
              "libgloo-dev and reconfigure)");
}
Distributed::~Distributed() = default;
void Distributed::averageGradients(const std::vector<torch::Tensor>&, std::vector<double>&) {}
double Distributed::sum(double v) { return v; }
torch::Tensor Distributed::allReduceSum(const torch::Tensor& t) { return t; }
void Distributed::broadcast(const std::vector<torch::Tensor>&) {}
void Distributed::barrier() {}
#endif

}  // namespace td::engine::train
