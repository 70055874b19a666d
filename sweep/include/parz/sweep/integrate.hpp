// The segment integral of the emission-absorption model (design §3.5). For a segment of
// length D whose scalar runs linearly from s_f (front) to s_b (back), it is split at transfer-
// function control points strictly inside (s_f, s_b); on each piece colour L and extinction
// tau are linear, a = tau_f D, b = (tau_b - tau_f) D, and
//   C = L_f (1 - Psi) + L_b (Psi - zeta),  zeta = exp(-(a + b/2)),
//   Psi = integral_0^1 exp(-(a u + b u^2 / 2)) du,
// evaluated stably in every regime (thin, thick, nearly equal ends, infinite tau).
// Pure functions: thread-safe. Shared by the sweep, the oracle and the tests.
#pragma once
#include <array>
#include <cstddef>

#include "parz/sweep/transfer_function.hpp"

namespace parz::sweep {

/// The two weights of one linear piece: C = L_f * front + L_b * back, transmittance zeta.
struct PieceWeights {
  double front = 0;  ///< 1 - Psi
  double back = 0;   ///< Psi - zeta
  double zeta = 1;
};

/// Weights for tau_f * D = a, (tau_b - tau_f) * D = b (a >= 0, a + b >= 0; either may be +inf).
PieceWeights piece_weights(double a, double b);

/// Psi by the closed forms only (erfcx / Dawson / expm1), for tests and the bench.
double psi_closed_form(double a, double b);

/// A segment's premultiplied emission in N colour channels (3: RGB; 1: the one channel of a
/// grey transfer function, TransferFunction::grey()) and its transmittance.
template <std::size_t N>
struct SegmentColour {
  std::array<double, N> rgb{};  ///< premultiplied emission of the segment
  double zeta = 1;              ///< its transmittance
};
using SegmentColor = SegmentColour<3>;

/// Integrate a segment of length D (world units) from scalar s_f to s_b.
SegmentColor integrate_segment(const TransferFunction& tf, double s_f, double s_b, double D);

}  // namespace parz::sweep
