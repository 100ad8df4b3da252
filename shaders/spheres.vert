#version 450 core
// Sphere impostors: one camera-facing quad per grain (instanced), ray-cast in spheres.frag.
layout(location = 0) in vec2 corner;  // per vertex, (-1,-1) .. (1,1)
layout(location = 1) in vec4 sphere;  // per instance: centre relative to the camera target (m), radius (m)
layout(location = 2) in vec4 color;   // per instance, RGBA

uniform mat4 view;        // camera-target-relative world -> view space
uniform mat4 projection;
uniform int perspective;  // 0: orthographic

out vec3 vCentre;  // view space
out float vRadius;
out vec3 vPosition;  // this quad point, view space
out vec4 vColor;

void main() {
  vec4 c = view * vec4(sphere.xyz, 1.0);
  float r = sphere.w;
  // A perspective silhouette is larger than the sphere's cross-section: grow the quad and bring it in
  // front of the centre.
  float grow = perspective != 0 ? 1.5 : 1.0;
  vec3 p = c.xyz + vec3(corner * r * grow, perspective != 0 ? r : 0.0);
  vCentre = c.xyz;
  vRadius = r;
  vPosition = p;
  vColor = color;
  gl_Position = projection * vec4(p, 1.0);
}
