#version 450 core
// Ray-sphere intersection per pixel: exact silhouettes and depths, Lambert shading with an ambient term.
in vec3 vCentre;
in float vRadius;
in vec3 vPosition;
in vec4 vColor;

uniform mat4 projection;
uniform int perspective;

out vec4 fragColor;

void main() {
  // The ray starts on the quad, next to the sphere, so that every difference stays small in float (the
  // eye is far away compared with a grain: from the eye, r^2 would vanish in |centre|^2).
  vec3 origin = vPosition;
  vec3 direction = perspective != 0 ? normalize(vPosition) : vec3(0.0, 0.0, -1.0);
  vec3 oc = origin - vCentre;
  float b = dot(oc, direction);
  float c = dot(oc, oc) - vRadius * vRadius;
  float h = b * b - c;
  if (h < 0.0) discard;
  float t = -b - sqrt(h);
  vec3 hit = origin + t * direction;
  vec3 n = (hit - vCentre) / vRadius;
  vec4 clip = projection * vec4(hit, 1.0);
  gl_FragDepth = 0.5 * (clip.z / clip.w) + 0.5;
  float light = 0.35 + 0.65 * max(dot(n, normalize(vec3(0.35, 0.55, 1.0))), 0.0);
  fragColor = vec4(vColor.rgb * light, 1.0);
}
