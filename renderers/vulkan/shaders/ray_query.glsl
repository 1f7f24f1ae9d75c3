// The "ray-query" traversal: VK_KHR_ray_query against the scene's top-level acceleration
// structure (src/accel.h): an instance per mesh with the frame's transform over a bottom level
// of the mesh's local triangles. The instance's custom index is the mesh's first triangle in
// tris[], so custom index + primitive index is the triangle index of the host array. Opaque
// geometry: no candidate needs the shader's decision.
#ifndef VR_RAY_QUERY_GLSL
#define VR_RAY_QUERY_GLSL

layout(set = 0, binding = ACCEL_BINDING) uniform accelerationStructureEXT sceneAccel;   // the last binding

Hit traceRayQuery(vec3 o, vec3 d, float tmin, float tmax, bool anyHit) {
  Hit h;
  h.valid = false; h.t = tmax; h.mesh = -1; h.prim = 0; h.tri = -1;
  // The interface's interval is open; ray query's is closed: start one float step above tmin.
  float qmin = max(tmin, 0.0) > 0.0 ? uintBitsToFloat(floatBitsToUint(tmin) + 1u) : 0.0;
  if (!(tmax > qmin)) return h;
  uint flags = gl_RayFlagsOpaqueEXT | (anyHit ? gl_RayFlagsTerminateOnFirstHitEXT : 0u);
  rayQueryEXT q;
  rayQueryInitializeEXT(q, sceneAccel, flags, 0xFFu, o, qmin, d, min(tmax, 3.0e38));
  while (rayQueryProceedEXT(q)) {}
  if (rayQueryGetIntersectionTypeEXT(q, true) == gl_RayQueryCommittedIntersectionTriangleEXT) {
    float t = rayQueryGetIntersectionTEXT(q, true);
    if (t < tmax) {
      h.valid = true;
      h.t = t;
      h.tri = rayQueryGetIntersectionInstanceCustomIndexEXT(q, true) + rayQueryGetIntersectionPrimitiveIndexEXT(q, true);
    }
  }
  return h;
}

#endif
