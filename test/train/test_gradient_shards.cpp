// Training on every core (hcp/train/gradient_shards.h, docs/teacher.md): a step's batch in
// train.shards shards, one thread each. The result depends on the shard count only: 2 shards on
// 1 thread and on 2 threads give the same bits, and end where 1 shard ends to 1e-5 after 20
// steps; a resumed sharded run is exact; a batch that does not divide is refused naming the key.
#include <torch/torch.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <filesystem>

#include "hcp/train/gradient_shards.h"
#include "test/support/checkpoint_weights.h"
#include "test/support/run_process.h"
#include "test/support/toy_cli_run.h"

namespace fs = std::filesystem;
using namespace hcp::test;

TEST_CASE("gradient shards: the mean of the shards' gradients, in shard order", "[train]") {
  const torch::Tensor a = torch::zeros({3}, torch::requires_grad());
  const torch::Tensor b = torch::zeros({3}, torch::requires_grad());
  const torch::Tensor c = torch::zeros({2}, torch::requires_grad());  // no gradient in shard 0
  const torch::Tensor a1 = torch::zeros({3}, torch::requires_grad());
  const torch::Tensor b1 = torch::zeros({3}, torch::requires_grad());  // no gradient in shard 1
  const torch::Tensor c1 = torch::zeros({2}, torch::requires_grad());
  ((a * torch::tensor({1.0f, 2.0f, 3.0f})).sum() + (b * 4.0f).sum()).backward();
  ((a1 * torch::tensor({3.0f, 2.0f, 1.0f})).sum() + (c1 * 2.0f).sum()).backward();
  hcp::train::GradientShards::reduce({{a, b, c}, {a1, b1, c1}});
  CHECK(torch::equal(a.grad(), torch::tensor({2.0f, 2.0f, 2.0f})));
  CHECK(torch::equal(b.grad(), torch::tensor({2.0f, 2.0f, 2.0f})));
  CHECK(torch::equal(c.grad(), torch::tensor({1.0f, 1.0f})));
  CHECK_FALSE(a1.grad().defined());  // the other shards' gradients are reset
  CHECK_FALSE(c1.grad().defined());
}

TEST_CASE("gradient shards run every shard once, on one intra-op thread each", "[train]") {
  hcp::train::GradientShards shards(4, 2);
  CHECK(shards.count() == 4);
  CHECK(shards.workers() == 2);
  CHECK(shards.intra_op_threads() == 1);
  std::atomic<int> seen{0}, wrong_threads{0};
  shards.run([&](int s) {
    seen += 1 << s;
    if (at::get_num_threads() != 1) ++wrong_threads;
  });
  CHECK(seen == 15);
  CHECK(wrong_threads == 0);
  CHECK(hcp::train::GradientShards(1, 4).intra_op_threads() == 4);  // one shard: intra-op only
  CHECK(hcp::train::GradientShards(2, 1).workers() == 1);           // one thread: in turn
}

TEST_CASE("2 gradient shards train the teacher the same on 1 and 2 threads, as 1 shard does",
          "[train][cli]") {
  ToyCliRun toy;
  const fs::path one = toy.run("train toy.yaml");
  const fs::path serial = toy.run("train toy.yaml train.shards=2 runtime.threads=1");
  const fs::path parallel = toy.run("train toy.yaml train.shards=2 runtime.threads=2");
  CHECK(max_difference(checkpoint_weights(serial / "teacher.ckpt", false),
                       checkpoint_weights(parallel / "teacher.ckpt", false)) == 0.0);
  CHECK(max_difference(checkpoint_weights(one / "teacher.ckpt", false),
                       checkpoint_weights(parallel / "teacher.ckpt", false)) < 1e-5);
  CHECK(read_text(serial / "metrics.csv") != read_text(one / "metrics.csv"));  // not 1 shard
  CHECK_THAT(read_text(parallel / "log.txt"),
             Catch::Contains("2 gradient shards of 16 windows on 2 thread(s)"));

  // Resume the 2-thread run from its step-10 checkpoint (in a copy of the folder): bit for bit.
  const fs::path copy = toy.dir.path() / "resumed";
  fs::copy(parallel, copy, fs::copy_options::recursive);
  fs::remove(copy / "checkpoints" / "step_00000020.ckpt");
  toy.run("train train.shards=2 runtime.threads=2 --resume '" +
          (copy / "checkpoints" / "step_00000010.ckpt").string() + "'");
  CHECK(max_difference(checkpoint_weights(parallel / "checkpoints" / "step_00000020.ckpt", false),
                       checkpoint_weights(copy / "checkpoints" / "step_00000020.ckpt", false)) ==
        0.0);
}

TEST_CASE("2 gradient shards distil the student the same on 1 and 2 threads, as 1 shard does",
          "[train][cli]") {
  ToyCliRun toy;
  const fs::path teacher = toy.run("train toy.yaml train.steps=5") / "teacher.ckpt";
  const std::string distill = "distill toy.yaml --teacher '" + teacher.string() + "'";
  const fs::path one = toy.run(distill);
  const fs::path serial = toy.run(distill + " distill.shards=2 runtime.threads=1");
  const fs::path parallel = toy.run(distill + " distill.shards=2 runtime.threads=2");
  CHECK(max_difference(checkpoint_weights(serial / "student.ckpt", true),
                       checkpoint_weights(parallel / "student.ckpt", true)) == 0.0);
  CHECK(max_difference(checkpoint_weights(one / "student.ckpt", true),
                       checkpoint_weights(parallel / "student.ckpt", true)) < 1e-5);
}

TEST_CASE("a batch that does not divide into the gradient shards is refused, naming the key",
          "[train][cli]") {
  ToyCliRun toy;
  const auto r = run_hcp("train toy.yaml train.shards=3", toy.dir.path());
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Contains("train.batch_size = 32 does not divide evenly over 3 "
                                    "gradient shards (train.shards)"));
  CHECK_FALSE(fs::exists(toy.dir.path() / "runs"));
}
