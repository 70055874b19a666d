// The segment integral's common case inline, for the kernel's own files (not installed, and
// built only with the kernel module's flags: -ffp-contract=off, its instruction set). Most
// segments lie inside one split interval of the transfer function, one piece whose weights
// are all there is to compute; inline, the kernel's per-segment call returns its colour in
// registers. integrate_segment() (integrate.hpp) is this function, out of line: the same bits.
#pragma once
#include <array>
#include <cstddef>

#include "parz/sweep/integrate.hpp"

namespace parz::sweep::detail {

/// integrate_segment() for a segment whose ends lie in different split intervals,
/// i_f = tf.interval(s_f) != i_b = tf.interval(s_b): one piece per interval (integrate.cpp).
SegmentColor integrate_segment_split(const TransferFunction& tf, double s_f, double s_b, double D, std::size_t i_f,
                                     std::size_t i_b);

inline SegmentColor integrate_segment_inline(const TransferFunction& tf, double s_f, double s_b, double D) {
  SegmentColor out;
  if (!(D > 0)) return out;
  const std::size_t i_f = tf.interval(s_f), i_b = tf.interval(s_b);
  if (i_f != i_b) return integrate_segment_split(tf, s_f, s_b, D, i_f, i_b);
  const double tau0 = tf.tau_in(i_f, s_f), tau1 = tf.tau_in(i_f, s_b);
  if (tau0 > 0 || tau1 > 0) {
    const std::array<double, 3> L0 = tf.rgb_in(i_f, s_f), L1 = tf.rgb_in(i_f, s_b);
    const PieceWeights w = piece_weights(tau0 * D, (tau1 - tau0) * D);
    for (int c = 0; c < 3; ++c) out.rgb[c] = L0[c] * w.front + L1[c] * w.back;
    out.zeta = w.zeta;
  }
  return out;
}

}  // namespace parz::sweep::detail
