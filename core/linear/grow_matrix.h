// GrowMatrix: a dense column-major matrix whose storage only grows (STYLE.md §5, issue 14).
// reshape() to any shape whose size (rows·cols) is at most the largest so far reuses the
// buffer, so a matrix that is re-formed at a different size every update (a clique's
// conditional and marginal, the elimination's scratch) allocates nothing once warm.
// Eigen::MatrixXd::resize frees and allocates whenever rows·cols changes. The matrix is a
// contiguous Map over the buffer's head: it binds to Eigen::Ref without a copy.
#pragma once

#include <Eigen/Core>

namespace canopy {

class GrowMatrix {
 public:
  // rows x cols; contents unspecified (the buffer's, which may be stale).
  void reshape(Eigen::Index rows, Eigen::Index cols) {
    if (buffer_.size() < rows * cols) buffer_.resize(rows * cols);
    rows_ = rows;
    cols_ = cols;
  }
  Eigen::Map<Eigen::MatrixXd> matrix() { return {buffer_.data(), rows_, cols_}; }
  Eigen::Map<const Eigen::MatrixXd> matrix() const { return {buffer_.data(), rows_, cols_}; }
  Eigen::Index rows() const { return rows_; }
  Eigen::Index cols() const { return cols_; }

 private:
  Eigen::VectorXd buffer_;  // at least rows_·cols_ entries
  Eigen::Index rows_ = 0;
  Eigen::Index cols_ = 0;
};

}  // namespace canopy
