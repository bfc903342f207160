#pragma once
// Eigen views of float buffers and a Linear's product on them, for the
// executors' loops (internal to models/executors/).
#include <torch/nn/modules/linear.h>

#include <Eigen/Core>

namespace exac::models {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMap = Eigen::Map<const RowMatrix>;
using MutableMap = Eigen::Map<RowMatrix>;

// out[rows, n] = x[rows, in] * W^T + b for a Linear's weight [n, in] and bias [n].
inline void linear(const ConstMap& x, const torch::nn::Linear& l, MutableMap out) {
  const ConstMap w(l->weight.data_ptr<float>(), l->weight.size(0), l->weight.size(1));
  const Eigen::Map<const Eigen::RowVectorXf> b(l->bias.data_ptr<float>(), l->bias.size(0));
  out.noalias() = x * w.transpose();
  out.rowwise() += b;
}

}  // namespace exac::models
