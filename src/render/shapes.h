#pragma once
// Oriented shapes as triangle meshes for the built-in scenes: the Scene builder helpers are axis-aligned
// boxes, rectangles and spheres; leaves, twigs, poles and tilted plates need these.
#include <string>
#include "core/vec.h"
#include "render/scene.h"

namespace pf::render {

// A flat ellipse centre + cos(t) a + sin(t) b (a, b are the semi-axis vectors), as a fan of
// `segments` triangles; its normal is a x b.
Mesh ellipse_mesh(const Vec3& centre, const Vec3& a, const Vec3& b, int segments = 16);
// A closed cylinder (capped prism of `sides` sides) of radius r around the segment p0-p1, outward normals.
Mesh cylinder_mesh(const Vec3& p0, const Vec3& p1, double radius, int sides = 8);
// A box centre +- half.x ex +- half.y ey +- half.z ez with orthonormal axes (ex, ey, ez), outward normals.
Mesh oriented_box_mesh(const Vec3& centre, const Vec3& ex, const Vec3& ey, const Vec3& ez, const Vec3& half);

// Adds the mesh with its material and records an ObjectInfo of type "mesh" (bounding box), marked as
// an occluder when `occluder`; returns the mesh index.
int add_mesh_object(Scene* scene, Mesh mesh, const Material& m, const std::string& name, bool occluder);

// Unit vector at `tilt` radians from n, turned about n by `azimuth` radians (from an arbitrary frame).
Vec3 tilted(const Vec3& n, double tilt, double azimuth);

}  // namespace pf::render
