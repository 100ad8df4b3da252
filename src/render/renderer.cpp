#include "render/renderer.hpp"

#include "core/data_directory.hpp"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>
#include <GL/osmesa.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace gd {

namespace {

using Mat4 = std::array<double, 16>;  // column-major, as OpenGL

Mat4 multiply(const Mat4& a, const Mat4& b) {
  Mat4 r{};
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 4; ++row) {
      double s = 0.0;
      for (int k = 0; k < 4; ++k)
        s += a[k * 4 + row] * b[c * 4 + k];
      r[c * 4 + row] = s;
    }
  return r;
}

// View matrix for a camera at the origin of camera-relative coordinates (the target), looking along d.
Mat4 viewMatrix(const Camera& cam) {
  const Vec3 f = cam.direction * (1.0 / norm(cam.direction));
  Vec3 s = cross(f, cam.up);
  s = s * (1.0 / norm(s));
  const Vec3 u = cross(s, f);
  // The eye sits at -f * distance from the target (orthographic: far enough that everything is in front).
  const double back = cam.perspective ? cam.distance : 1.0;
  Mat4 m{s.x, u.x, -f.x, 0, s.y, u.y, -f.y, 0, s.z, u.z, -f.z, 0, 0, 0, -back, 1};
  return m;
}

// `n`, `f`: the depth range (m from the eye) that holds what is drawn, so that the 24-bit depth buffer
// resolves it finely (its resolution is (f - n) / 2^24).
Mat4 projectionMatrix(const Camera& cam, double aspect, double n = -1.0, double f = -1.0) {
  Mat4 p{};
  if (n < 0.0) n = cam.perspective ? 0.01 * cam.distance : 0.0;
  if (f <= n) f = cam.perspective ? 10.0 * cam.distance : 2.0;
  if (!cam.perspective) {
    // Orthographic window centred on the target, the eye 1 m behind it.
    p[0] = 2.0 / cam.width;
    p[5] = 2.0 / cam.height;
    p[10] = -2.0 / (f - n);
    p[14] = -(f + n) / (f - n);
    p[15] = 1.0;
  } else {
    const double t = 1.0 / std::tan(0.5 * cam.fovY);
    p[0] = t / aspect;
    p[5] = t;
    p[10] = -(f + n) / (f - n);
    p[11] = -1.0;
    p[14] = -2.0 * f * n / (f - n);
  }
  return p;
}

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read shader");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

GLuint compile(GLenum type, const std::string& source, const std::string& name) {
  GLuint s = glCreateShader(type);
  const char* text = source.c_str();
  glShaderSource(s, 1, &text, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw std::runtime_error(name + ": " + log);
  }
  return s;
}

}  // namespace

std::string findShaderDirectory() {
#ifdef GRAINDROP_SOURCE_SHADERS
  const char* source = GRAINDROP_SOURCE_SHADERS;
#else
  const char* source = nullptr;
#endif
  const std::string d =
      findDataDirectory("GRAINDROP_SHADERS", "shaders", source, {"spheres.vert", "spheres.frag"});
  if (d.empty())
    throw std::runtime_error("cannot find the shaders (spheres.vert, spheres.frag): set GRAINDROP_SHADERS");
  return d;
}

struct SphereRenderer::Impl {
  OSMesaContext context = nullptr;
  std::vector<std::uint8_t> buffer;  // OSMesa's colour buffer, rows bottom-up
  GLuint program = 0, vao = 0, corners = 0, instances = 0;
  GLint uView = -1, uProjection = -1, uPerspective = -1, uProjectionFrag = -1, uPerspectiveFrag = -1;
  std::vector<float> data;  // per instance: x, y, z, r (floats) and the colour (4 bytes)
  bool tryMakeCurrent(int w, int h) {
    return OSMesaMakeCurrent(context, buffer.data(), GL_UNSIGNED_BYTE, w, h);
  }
  void makeCurrent(int w, int h) {
    if (!tryMakeCurrent(w, h)) throw std::runtime_error("OSMesaMakeCurrent failed");
  }
};

SphereRenderer::SphereRenderer(int width, int height, const std::string& shaderDirectory)
    : impl_(std::make_unique<Impl>()), width_(width), height_(height) {
  if (width < 1 || height < 1) throw std::invalid_argument("image size must be positive");
  const int attributes[] = {OSMESA_FORMAT,
                            OSMESA_RGBA,
                            OSMESA_DEPTH_BITS,
                            24,
                            OSMESA_PROFILE,
                            OSMESA_CORE_PROFILE,
                            OSMESA_CONTEXT_MAJOR_VERSION,
                            4,
                            OSMESA_CONTEXT_MINOR_VERSION,
                            5,
                            0};
  impl_->context = OSMesaCreateContextAttribs(attributes, nullptr);
  if (!impl_->context) throw std::runtime_error("OSMesa: cannot create an OpenGL 4.5 core context");
  impl_->buffer.resize(std::size_t(width) * height * 4);
  impl_->makeCurrent(width, height);
  OSMesaPixelStore(OSMESA_Y_UP, 1);

  const GLuint vs = compile(GL_VERTEX_SHADER, readFile(shaderDirectory + "/spheres.vert"), "spheres.vert");
  const GLuint fs = compile(GL_FRAGMENT_SHADER, readFile(shaderDirectory + "/spheres.frag"), "spheres.frag");
  impl_->program = glCreateProgram();
  glAttachShader(impl_->program, vs);
  glAttachShader(impl_->program, fs);
  glLinkProgram(impl_->program);
  GLint ok = 0;
  glGetProgramiv(impl_->program, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetProgramInfoLog(impl_->program, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("shader link: ") + log);
  }
  glDeleteShader(vs);
  glDeleteShader(fs);
  impl_->uView = glGetUniformLocation(impl_->program, "view");
  impl_->uProjection = glGetUniformLocation(impl_->program, "projection");
  impl_->uPerspective = glGetUniformLocation(impl_->program, "perspective");

  glGenVertexArrays(1, &impl_->vao);
  glBindVertexArray(impl_->vao);
  const float quad[] = {-1, -1, 1, -1, -1, 1, 1, 1};
  glGenBuffers(1, &impl_->corners);
  glBindBuffer(GL_ARRAY_BUFFER, impl_->corners);
  glBufferData(GL_ARRAY_BUFFER, sizeof quad, quad, GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, nullptr);
  glGenBuffers(1, &impl_->instances);
  glBindBuffer(GL_ARRAY_BUFFER, impl_->instances);
  const GLsizei stride = 5 * sizeof(float);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, stride, nullptr);
  glVertexAttribDivisor(1, 1);
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 4, GL_UNSIGNED_BYTE, GL_TRUE, stride, reinterpret_cast<void*>(4 * sizeof(float)));
  glVertexAttribDivisor(2, 1);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
}

SphereRenderer::~SphereRenderer() {
  if (impl_->context) {
    // Without a current context the GL objects go with it; a destructor must not throw.
    if (impl_->tryMakeCurrent(width_, height_)) {
      glDeleteBuffers(1, &impl_->instances);
      glDeleteBuffers(1, &impl_->corners);
      glDeleteVertexArrays(1, &impl_->vao);
      glDeleteProgram(impl_->program);
    }
    OSMesaDestroyContext(impl_->context);
  }
}

Image SphereRenderer::draw(const std::vector<Vec3>& centres, const std::vector<double>& radii,
                           const std::vector<Rgba>& colors, const Camera& camera, Rgba background) {
  impl_->makeCurrent(width_, height_);
  const std::size_t n = centres.size();
  impl_->data.resize(5 * n);
  float* d = impl_->data.data();
  const Mat4 view = viewMatrix(camera);
  double nearest = std::numeric_limits<double>::infinity(), farthest = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 p = centres[i] - camera.target;  // double, then float: small numbers near the view
    d[5 * i] = float(p.x), d[5 * i + 1] = float(p.y), d[5 * i + 2] = float(p.z),
          d[5 * i + 3] = float(radii[i]);
    std::memcpy(&d[5 * i + 4], colors[i].data(), 4);
    const double depth = -(view[2] * p.x + view[6] * p.y + view[10] * p.z + view[14]);
    nearest = std::min(nearest, depth - 2.0 * radii[i]);
    farthest = std::max(farthest, depth + 2.0 * radii[i]);
  }
  if (!(nearest < farthest)) nearest = -1.0, farthest = -1.0;  // nothing drawn: the defaults
  if (camera.perspective) nearest = std::max(nearest, 1e-3 * camera.distance);
  glViewport(0, 0, width_, height_);
  glClearColor(background[0] / 255.f, background[1] / 255.f, background[2] / 255.f, 1.f);
  glClearDepth(1.0);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glUseProgram(impl_->program);
  const Mat4 projection = projectionMatrix(camera, double(width_) / height_, nearest, farthest);
  float v[16], p[16];
  for (int k = 0; k < 16; ++k)
    v[k] = float(view[k]), p[k] = float(projection[k]);
  glUniformMatrix4fv(impl_->uView, 1, GL_FALSE, v);
  glUniformMatrix4fv(impl_->uProjection, 1, GL_FALSE, p);
  glUniform1i(impl_->uPerspective, camera.perspective ? 1 : 0);
  glBindVertexArray(impl_->vao);
  glBindBuffer(GL_ARRAY_BUFFER, impl_->instances);
  glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(impl_->data.size() * sizeof(float)), impl_->data.data(),
               GL_STREAM_DRAW);
  if (n) glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, GLsizei(n));
  glFinish();
  Image img(width_, height_);
  const std::size_t row = std::size_t(width_) * 4;
  for (int y = 0; y < height_; ++y)  // OSMesa's rows are bottom-up
    std::memcpy(img.pixels.data() + std::size_t(y) * row,
                impl_->buffer.data() + std::size_t(height_ - 1 - y) * row, row);
  return img;
}

Vec3 SphereRenderer::project(const Vec3& point, const Camera& camera) const {
  return project(std::vector<Vec3>{point}, camera)[0];
}

std::vector<Vec3> SphereRenderer::project(const std::vector<Vec3>& points, const Camera& camera) const {
  const Mat4 v = viewMatrix(camera);
  const Mat4 m = multiply(projectionMatrix(camera, double(width_) / height_), v);
  std::vector<Vec3> out(points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Vec3 q = points[k] - camera.target;
    double clip[4];
    for (int r = 0; r < 4; ++r)
      clip[r] = m[r] * q.x + m[4 + r] * q.y + m[8 + r] * q.z + m[12 + r];
    const double x = clip[0] / clip[3], y = clip[1] / clip[3];
    const double depth = -(v[2] * q.x + v[6] * q.y + v[10] * q.z + v[14]);
    out[k] = {(x + 1.0) * 0.5 * width_, (1.0 - y) * 0.5 * height_, depth};
  }
  return out;
}

double SphereRenderer::pixelsPerMetre(const Camera& camera) const {
  if (!camera.perspective) return width_ / camera.width;
  return 0.5 * height_ / (camera.distance * std::tan(0.5 * camera.fovY));
}

}  // namespace gd
