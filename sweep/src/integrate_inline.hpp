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
/// N colour channels: 3, or 1 for a grey transfer function (the first channel's bits).
template <std::size_t N>
SegmentColour<N> integrate_segment_split(const TransferFunction& tf, double s_f, double s_b, double D, std::size_t i_f,
                                         std::size_t i_b);

template <std::size_t N = 3>
inline SegmentColour<N> integrate_segment_inline(const TransferFunction& tf, double s_f, double s_b, double D) {
  SegmentColour<N> out;
  if (!(D > 0)) return out;
  const std::size_t i_f = tf.interval(s_f), i_b = tf.interval(s_b);
  if (i_f != i_b) return integrate_segment_split<N>(tf, s_f, s_b, D, i_f, i_b);
  const double tau0 = tf.tau_in(i_f, s_f), tau1 = tf.tau_in(i_f, s_b);
  if (tau0 > 0 || tau1 > 0) {
    const std::array<double, N> L0 = tf.colour_in<N>(i_f, s_f), L1 = tf.colour_in<N>(i_f, s_b);
    const PieceWeights w = piece_weights(tau0 * D, (tau1 - tau0) * D);
    for (std::size_t c = 0; c < N; ++c) out.rgb[c] = L0[c] * w.front + L1[c] * w.back;
    out.zeta = w.zeta;
  }
  return out;
}

}  // namespace parz::sweep::detail
