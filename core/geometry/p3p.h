#pragma once
// Minimal absolute pose from three bearing/point pairs (P3P), after Persson & Nordberg's
// "Lambda Twist" (ECCV 2018): the three distance constraints on the depths lambda_i are two conics
// in P^2; a degenerate member of their pencil is a pair of planes, each cutting out <= 2 solutions.
#include <Eigen/Core>

namespace dub4 {

constexpr int kMaxP3PSolutions = 4;

// bearings: unit (or any non-zero length) rays in the camera frame; points: the matching world points.
// Writes every real solution with positive depths, x_cam = R[k] * X + t[k], and returns how many (0..4).
// Returns 0 for degenerate input (collinear or coincident points, non-finite values).
int solve_p3p(const Eigen::Vector3d bearings[3], const Eigen::Vector3d points[3], Eigen::Matrix3d R[kMaxP3PSolutions],
              Eigen::Vector3d t[kMaxP3PSolutions]);

}  // namespace dub4
