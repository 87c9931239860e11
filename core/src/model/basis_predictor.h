// Mesh prediction of the packed basis (docs/model-format.md): a reversible, integer-exact transform
// of one chunk of quantised basis values, applied before meshoptimizer's vertex codec encodes the
// chunk and undone after it decodes it.
//
// A principal direction is a smooth field over the body surface, so a vertex's value is close to
// what its already-listed neighbours predict, far closer than to the value of the vertex listed
// just before it (all the codec predicts from: after a backtrack of the depth-first order that one
// is not even a neighbour). The stored form therefore carries, per vertex and value, the residual
// against a mesh prediction:
//   - the parallelogram predictions b + c − a of every triangle (v, b, c) whose edge (b, c) has an
//     earlier-listed vertex a on its other side (exact for a linear field), averaged, and averaged
//     with the mean of v's earlier-listed neighbours (which damps the parallelograms' noise);
//   - only the mean where there is no such parallelogram;
//   - the previous listed vertex's value where no neighbour is listed yet (the first vertex of a
//     connected component), 0 for the very first vertex.
// The codec then deltas each byte against the previous vertex's byte; differencing residuals
// again would double their noise, so the residuals are written as running sums, byte by byte, of a
// balanced split r = 256·hi + lo (lo, hi signed bytes): the codec's byte deltas are then exactly
// lo and hi, small for small residuals, the high byte 0 while |r| < 128.
//
// Everything wraps modulo 2^16 (and 2^8 per byte), so fromStoredForm inverts toStoredForm exactly
// for every int16 input and turns any bytes whatsoever (a hostile file) into some int16 values
// without overflow or undefined behaviour; predictions are formed in int64 from int16 values.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace bodyfit::packing {

// For each vertex of a traversal order, what its prediction reads: its earlier-listed neighbours
// and its parallelograms, as positions in the order (all less than the vertex's own position).
struct BasisPredictor {
  std::size_t vertexCount = 0;                  // order.size()
  std::vector<std::size_t> neighbourStart;      // vertexCount + 1 offsets into neighbours
  std::vector<uint32_t> neighbours;             // earlier-listed neighbours, ascending
  std::vector<std::size_t> parallelogramStart;  // vertexCount + 1 offsets into parallelograms
  std::vector<uint32_t> parallelograms;         // triples (b, c, a): prediction b + c − a
};

// The predictor of the vertices listed in `order` (order[i]: the template index of the i-th
// vertex; meshOrder's, a permutation of 0 .. V − 1), from the template's triangles. Any input is
// safe: triangles with an index the order does not list (or ≥ order.size()) or with a repeated
// vertex are ignored, repeated triangles count once, a repeated entry of `order` counts at its
// first position, and each triangle gives at most one parallelogram (through the earliest-listed
// vertex across the edge opposite its latest-listed corner) and a vertex keeps at most 64 (the
// earliest) of its earlier neighbours and of its parallelograms, so time, memory and the
// prediction's integer range stay bounded for any mesh, non-manifold or not. The encoder and
// decoder must build it from the same faces and order.
BasisPredictor makeBasisPredictor(const std::vector<uint32_t>& faces,
                                  const std::vector<uint32_t>& order);

// In place: `values` holds predictor.vertexCount vertices of `perVertex` int16 values each,
// vertex-major in the traversal order (a codec chunk: its components' x, y, z and any padding);
// each value column is predicted independently. toStoredForm turns them into the stored form,
// fromStoredForm back. Both return false, leaving `values` unchanged, when perVertex is 0 or
// values.size() is not vertexCount · perVertex.
bool toStoredForm(const BasisPredictor& predictor, std::vector<int16_t>& values,
                  std::size_t perVertex);
bool fromStoredForm(const BasisPredictor& predictor, std::vector<int16_t>& values,
                    std::size_t perVertex);

}  // namespace bodyfit::packing
