#include "scene/scene.hpp"

#include <toml++/toml.h>
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "collision/stl.hpp"
#include "io/checkpoint.hpp"
#include "scene/fill.hpp"
#include "scene/units.hpp"

namespace gd {

SceneError::SceneError(const std::string& source, long line, const std::string& key,
                       const std::string& message)
    : std::runtime_error(source + (line > 0 ? ":" + std::to_string(line) : std::string()) +
                         (key.empty() ? std::string() : ": key '" + key + "'") + ": " + message),
      source_(source),
      key_(key),
      line_(line) {}

std::uint64_t SceneDesc::steps() const {
  // Time is an integer number of steps: the smallest count that covers the duration.
  return std::uint64_t(std::ceil(duration / dt * (1.0 - 1e-12)));
}

namespace {

std::string show(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

struct Context {
  std::string source;
  std::map<std::string, Override> overridden;  // key -> the --set or [[sweep]] value that wrote it
};

// Where an overridden value came from: the --set text, or the [[sweep]]'s file and line (and which value).
ValueOrigin originOf(const Override& o, const std::string& key) {
  if (o.source.empty()) return {"--set " + o.text(), 0, key, ""};
  return {o.source, o.line, key, " (the [[sweep]] value " + o.text() + ")"};
}

// An error in an overridden value names where the value came from: the --set text, or the scene file's
// [[sweep]] line.
[[noreturn]] void refuseOverride(const Override& o, const std::string& key, const std::string& message) {
  const ValueOrigin w = originOf(o, key);
  throw SceneError(w.source, w.line, key, message + w.note);
}

// Where a key's value came from, as fail names it: an override's origin, else the scene file's line.
ValueOrigin originOf(const Context& c, long line, const std::string& key) {
  auto it = c.overridden.find(key);
  return it == c.overridden.end() ? ValueOrigin{c.source, line, key, ""} : originOf(it->second, key);
}

// Where a value came from, as a warning names it: "file:line: key 'k'" (or the --set), and the sweep's note.
std::string describe(const ValueOrigin& o) {
  return o.source + (o.line > 0 ? ":" + std::to_string(o.line) : std::string()) + ": key '" + o.key + "'" +
         o.note;
}

[[noreturn]] void fail(const Context& c, long line, const std::string& key, const std::string& message) {
  auto it = c.overridden.find(key);
  if (it != c.overridden.end()) refuseOverride(it->second, key, message);
  throw SceneError(c.source, line, key, message);
}

// A TOML basic string of the text.
std::string quoted(const std::string& text) {
  std::string out = "\"";
  for (const char ch : text) {
    const unsigned char u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", unsigned(u));
      out += buf;
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

// A TOML value as TOML text that reads back to the same value (numbers to the bit); false for a table or a
// date.
bool valueText(const toml::node& n, std::string& out) {
  if (const auto* f = n.as_floating_point()) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, f->get());  // shortest text that reads back exactly
    out.assign(buf, r.ptr);
    // Still a TOML float ("3" would read as an integer, "-0" lose its sign); inf and nan contain an 'n'.
    if (out.find_first_of(".eEn") == std::string::npos) out += ".0";
    return true;
  }
  if (const auto* i = n.as_integer()) return out = std::to_string(i->get()), true;
  if (const auto* b = n.as_boolean()) return out = b->get() ? "true" : "false", true;
  if (const auto* t = n.as_string()) return out = quoted(t->get()), true;
  if (const auto* a = n.as_array()) {
    out = "[";
    for (std::size_t k = 0; k < a->size(); ++k) {
      std::string e;
      if (!valueText(*a->get(k), e)) return false;
      out += (k ? ", " : "") + e;
    }
    out += "]";
    return true;
  }
  return false;
}

// Letters, digits and ._+- kept, anything else _: a directory name.
std::string pathSafe(const std::string& text) {
  std::string out = text;
  for (char& ch : out)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '.' && ch != '_' && ch != '+' && ch != '-')
      ch = '_';
  return out;
}

long lineOf(const toml::node* n) {
  return n ? long(n->source().begin.line) : 0;
}

// Typed reading of one table, remembering which keys were read so that any other key is an error.
class Section {
 public:
  Section(const Context& c, const toml::table* t, std::string name, long line)
      : c_(c), t_(t), name_(std::move(name)), line_(line) {}

  bool has(const std::string& key) const { return t_ && t_->contains(key); }
  // Marks a key read by hand (arrays of another shape).
  void use(const std::string& key) { used_.insert(key); }
  std::string keyName(const std::string& key) const { return name_.empty() ? key : name_ + "." + key; }
  long lineOfKey(const std::string& key) const {
    const toml::node* n = t_ ? t_->get(key) : nullptr;
    return n ? lineOf(n) : line_;
  }
  [[noreturn]] void error(const std::string& key, const std::string& message) const {
    fail(c_, lineOfKey(key), keyName(key), message);
  }

  double number(const std::string& key, Quantity q, std::optional<double> fallback = std::nullopt) {
    used_.insert(key);
    const toml::node* n = t_ ? t_->get(key) : nullptr;
    if (!n) {
      if (!fallback) error(key, std::string("missing required value") + unitHint(q));
      return *fallback;
    }
    return toNumber(key, *n, q, fallback && *fallback == std::numeric_limits<double>::infinity());
  }

  Vec3 vector(const std::string& key, Quantity q, std::optional<Vec3> fallback = std::nullopt) {
    used_.insert(key);
    const toml::node* n = t_ ? t_->get(key) : nullptr;
    if (!n) {
      if (!fallback)
        error(key, std::string("missing required value (an array of three numbers)") + unitHint(q));
      return *fallback;
    }
    const toml::array* a = n->as_array();
    if (!a || a->size() != 3) error(key, "expected an array of three numbers");
    return {toNumber(key, *a->get(0), q), toNumber(key, *a->get(1), q), toNumber(key, *a->get(2), q)};
  }

  // [a, b]
  std::pair<double, double> pair(const std::string& key, Quantity q, std::pair<double, double> fallback) {
    used_.insert(key);
    const toml::node* n = t_ ? t_->get(key) : nullptr;
    if (!n) return fallback;
    const toml::array* a = n->as_array();
    if (!a || a->size() != 2) error(key, "expected an array of two numbers");
    return {toNumber(key, *a->get(0), q), toNumber(key, *a->get(1), q)};
  }

  // [a, b, ...], any length (empty when the key is absent), each a finite number or a value with a unit.
  std::vector<double> numbers(const std::string& key, Quantity q) {
    used_.insert(key);
    const toml::node* n = t_ ? t_->get(key) : nullptr;
    std::vector<double> out;
    if (!n) return out;
    const toml::array* a = n->as_array();
    if (!a) error(key, std::string("expected an array of numbers") + unitHint(q));
    for (const toml::node& e : *a)
      out.push_back(toNumber(key, e, q));
    return out;
  }

  bool boolean(const std::string& key, bool fallback) {
    used_.insert(key);
    const toml::node* n = t_ ? t_->get(key) : nullptr;
    if (!n) return fallback;
    if (!n->is_boolean()) error(key, "expected true or false");
    return n->as_boolean()->get();
  }

  std::string text(const std::string& key, std::optional<std::string> fallback = std::nullopt) {
    used_.insert(key);
    const toml::node* n = t_ ? t_->get(key) : nullptr;
    if (!n) {
      if (!fallback) error(key, "missing required value (a string)");
      return *fallback;
    }
    if (!n->is_string()) error(key, "expected a string");
    return n->as_string()->get();
  }

  std::int64_t integer(const std::string& key, std::int64_t fallback) {
    used_.insert(key);
    const toml::node* n = t_ ? t_->get(key) : nullptr;
    if (!n) return fallback;
    if (!n->is_integer()) error(key, "expected an integer");
    return n->as_integer()->get();
  }

  // Every key of the table must have been read.
  void finish() const {
    if (!t_) return;
    for (auto&& [k, v] : *t_) {
      const std::string key(k.str());
      if (!used_.count(key)) fail(c_, lineOf(&v), keyName(key), "unknown key" + suggestion());
    }
  }

  // Checks apply to values the scene gave; defaults are trusted (some are infinite).
  void positive(const std::string& key, double v) const {
    if (!has(key)) return;
    if (!(v > 0.0) || !std::isfinite(v)) error(key, "must be positive, got " + show(v));
  }
  void nonNegative(const std::string& key, double v) const {
    if (!has(key)) return;
    if (!(v >= 0.0) || !std::isfinite(v)) error(key, "must not be negative, got " + show(v));
  }
  long line() const { return line_; }

 private:
  static std::string unitHint(Quantity q) {
    return q == Quantity::Dimensionless ? std::string() : std::string(", SI unit ") + siUnit(q);
  }
  std::string suggestion() const {
    std::string known;
    for (const auto& k : used_)
      known += (known.empty() ? "" : ", ") + k;
    return known.empty() ? std::string() : " (known here: " + known + ")";
  }
  // A finite number: TOML also writes nan and inf, which no key takes (`infiniteDefault`: the key's default
  // is infinite, as a cylinder's length or a removal time, which the message then says).
  double toNumber(const std::string& key, const toml::node& n, Quantity q,
                  bool infiniteDefault = false) const {
    if (n.is_integer()) return double(n.as_integer()->get());
    if (n.is_floating_point()) {
      const double v = n.as_floating_point()->get();
      if (!std::isfinite(v))
        fail(c_, lineOf(&n), keyName(key),
             std::string("must be a finite number, got ") +
                 (std::isnan(v) ? "nan"
                  : v > 0.0     ? "inf"
                                : "-inf") +
                 (infiniteDefault ? " (leave the key out for infinite, its default)" : ""));
      return v;
    }
    if (n.is_string()) {
      double v;
      std::string why;
      if (!parseQuantity(n.as_string()->get(), q, v, why)) fail(c_, lineOf(&n), keyName(key), why);
      return v;
    }
    fail(c_, lineOf(&n), keyName(key), "expected a number" + unitHint(q));
  }

  const Context& c_;
  const toml::table* t_;
  std::string name_;
  long line_;
  std::set<std::string> used_;
};

const toml::table* subTable(const Context& c, const toml::table& root, const std::string& name) {
  const toml::node* n = root.get(name);
  if (!n) return nullptr;
  if (!n->is_table()) fail(c, lineOf(n), name, "expected a table [" + name + "]");
  return n->as_table();
}

std::vector<const toml::table*> tableArray(const Context& c, const toml::table& root,
                                           const std::string& name) {
  std::vector<const toml::table*> out;
  const toml::node* n = root.get(name);
  if (!n) return out;
  const toml::array* a = n->as_array();
  if (!a) fail(c, lineOf(n), name, "expected an array of tables [[" + name + "]]");
  for (const toml::node& e : *a) {
    if (!e.is_table()) fail(c, lineOf(&e), name, "expected an array of tables [[" + name + "]]");
    out.push_back(e.as_table());
  }
  return out;
}

void readInteraction(Section& s, InteractionParameters& p, const InteractionParameters& defaults, bool wall) {
  p.normalStiffness = s.number("kn", Quantity::Stiffness, defaults.normalStiffness);
  s.positive("kn", p.normalStiffness);
  p.tangentialStiffness =
      s.number("kt", Quantity::Stiffness, wall ? defaults.tangentialStiffness : p.normalStiffness);
  s.nonNegative("kt", p.tangentialStiffness);
  p.restitution = s.number("restitution", Quantity::Dimensionless, defaults.restitution);
  if (!(p.restitution > 0.0 && p.restitution <= 1.0))
    s.error("restitution", "must be in (0, 1], got " + show(p.restitution));
  p.tangentialRestitution =
      s.number("tangential_restitution", Quantity::Dimensionless, defaults.tangentialRestitution);
  if (s.has("tangential_restitution") && !(p.tangentialRestitution > 0.0 && p.tangentialRestitution <= 1.0))
    s.error("tangential_restitution", "must be in (0, 1], got " + show(p.tangentialRestitution));
  p.friction = s.number("friction", Quantity::Dimensionless, defaults.friction);
  s.nonNegative("friction", p.friction);
  p.cohesionForce = s.number("cohesion_force", Quantity::Force, wall ? 0.0 : defaults.cohesionForce);
  s.nonNegative("cohesion_force", p.cohesionForce);
  p.cohesionRange = s.number("cohesion_range", Quantity::Length, defaults.cohesionRange);
  s.nonNegative("cohesion_range", p.cohesionRange);
  if (p.cohesionForce > 0.0 && p.cohesionRange <= 0.0)
    s.error("cohesion_range", "must be positive when cohesion_force is set");
}

// "section.key" or "section.N.key" -> the table to write and the name errors use.
void applyOverride(const Context& c, toml::table& root, const Override& o,
                   std::map<std::string, Override>& record) {
  std::vector<std::string> parts;
  std::stringstream ss(o.path);
  for (std::string p; std::getline(ss, p, '.');)
    parts.push_back(p);
  if (parts.size() != 2 && parts.size() != 3) refuseOverride(o, o.path, "expected section.key=value");
  toml::table* target = nullptr;
  std::string name;
  if (parts.size() == 2) {
    toml::node* n = root.get(parts[0]);
    if (!n) {
      root.insert(parts[0], toml::table{});
      n = root.get(parts[0]);
    }
    target = n->as_table();
    name = parts[0] + "." + parts[1];
  } else {
    toml::node* n = root.get(parts[0]);
    toml::array* a = n ? n->as_array() : nullptr;
    char* end = nullptr;
    const long k = std::strtol(parts[1].c_str(), &end, 10);
    if (n && n->is_table())  // section.key.more: [section] is a table, and its keys hold no keys
      refuseOverride(o, o.path,
                     "expected section.key=value ([" + parts[0] + "] is a table, not an array of tables)");
    if (!a || *end != '\0' || k < 0 || std::size_t(k) >= a->size() || !a->get(std::size_t(k))->is_table())
      refuseOverride(o, o.path, "no [[" + parts[0] + "]] entry number " + parts[1]);
    target = a->get(std::size_t(k))->as_table();
    name = parts[0] + "[" + parts[1] + "]." + parts[2];
  }
  if (!target) refuseOverride(o, o.path, "'" + parts[0] + "' is not a table");
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + o.value);
  } catch (const toml::parse_error&) {
    try {
      parsed = toml::parse("v = \"" + o.value + "\"");  // a bare word: a string
    } catch (const toml::parse_error& e) {
      refuseOverride(o, name, std::string("cannot read the value: ") + std::string(e.description()));
    }
  }
  const toml::node* v = parsed.get("v");
  if (v->is_table() || v->is_array_of_tables())
    refuseOverride(o, name, "only scalar values and small arrays can be set");
  target->insert_or_assign(parts.back(), *v);
  record[name] = o;
  // dt and dt_over_tc are two ways to give one time step: setting one replaces the other where the file gave
  // it (both set by overrides stay a conflict, which the section reports).
  if (name == "simulation.dt" || name == "simulation.dt_over_tc") {
    const std::string other = name == "simulation.dt" ? "dt_over_tc" : "dt";
    if (!record.count("simulation." + other)) target->erase(other);
  }
  (void)c;
}

WallDesc readWall(Section& s, const Context& c, const std::filesystem::path& sceneDir) {
  WallDesc w;
  w.line = s.line();
  const std::string type = s.text("type");
  WallGeometry& g = w.geometry;
  if (type == "plane") {
    g.kind = WallKind::Plane;
    g.point = s.vector("point", Quantity::Length, Vec3{});
    g.axis = s.vector("normal", Quantity::Dimensionless);
  } else if (type == "cylinder") {
    g.kind = WallKind::Cylinder;
    g.point = s.vector("base", Quantity::Length, Vec3{});
    g.axis = s.vector("axis", Quantity::Dimensionless, Vec3{0, 0, 1});
    g.radius = s.number("radius", Quantity::Length);
    s.positive("radius", g.radius);
    g.length = s.number("length", Quantity::Length, std::numeric_limits<double>::infinity());
    s.positive("length", g.length);
  } else if (type == "plate") {
    g.kind = WallKind::Plate;
    g.point = s.vector("center", Quantity::Length, Vec3{});
    g.axis = s.vector("normal", Quantity::Dimensionless, Vec3{0, 0, 1});
    g.radius = s.number("hole_radius", Quantity::Length, 0.0);
    s.nonNegative("hole_radius", g.radius);
    g.outerRadius = s.number("outer_radius", Quantity::Length, std::numeric_limits<double>::infinity());
    if (!(g.outerRadius > g.radius)) s.error("outer_radius", "must exceed hole_radius");
    g.thickness = s.number("thickness", Quantity::Length, 0.0);
    s.nonNegative("thickness", g.thickness);
  } else if (type == "mesh") {
    g.kind = WallKind::Mesh;
    const std::string file = s.text("file");
    const double scale = s.number("scale", Quantity::Dimensionless, 1.0);
    s.positive("scale", scale);
    const Vec3 offset = s.vector("offset", Quantity::Length, Vec3{});
    std::filesystem::path p(file);
    if (p.is_relative()) p = sceneDir / p;
    w.meshFile = p.string();
    try {
      g.mesh = loadStl(w.meshFile, scale, offset);
    } catch (const std::exception& e) {
      s.error("file", e.what());
    }
  } else {
    s.error("type", "unknown wall type '" + type + "' (plane, cylinder, plate, mesh)");
  }
  if (g.kind != WallKind::Mesh) {
    const double l = norm(g.axis);
    if (!(l > 0.0)) s.error(g.kind == WallKind::Cylinder ? "axis" : "normal", "must not be the zero vector");
    g.axis = g.axis * (1.0 / l);
  }
  w.motion.velocity = s.vector("velocity", Quantity::Velocity, Vec3{});
  w.motion.moveStart = s.number("move_start", Quantity::Time, 0.0);
  w.motion.moveStop = s.number("move_stop", Quantity::Time, std::numeric_limits<double>::infinity());
  if (w.motion.moveStop < w.motion.moveStart) s.error("move_stop", "must not precede move_start");
  w.motion.removeAt = s.number("remove_at", Quantity::Time, std::numeric_limits<double>::infinity());
  s.nonNegative("remove_at", w.motion.removeAt);
  s.finish();
  (void)c;
  return w;
}

}  // namespace

std::vector<SweepPoint> sweepPoints(const SceneDesc& scene) {
  if (scene.sweeps.empty()) return {};
  std::vector<SweepPoint> points(1);
  for (const SweepDesc& d : scene.sweeps) {
    std::vector<SweepPoint> next;
    for (const SweepPoint& p : points)
      for (std::size_t v = 0; v < d.values.size(); ++v) {
        SweepPoint q = p;
        for (std::size_t key = 0; key < d.keys.size(); ++key) {
          q.overrides.push_back(
              {d.keys[key], d.values[v][key], d.source.empty() ? scene.path : d.source, d.line});
          q.values.emplace_back(d.keys[key], d.shown[v][key]);
          q.label += (q.label.empty() ? "" : ",") + pathSafe(d.keys[key]) + "=" + pathSafe(d.shown[v][key]);
        }
        next.push_back(std::move(q));
      }
    points = std::move(next);
  }
  return points;
}

Override parseOverride(const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || text.find('.') > eq)
    throw SceneError("--set " + text, 0, "", "expected section.key=value");
  return {text.substr(0, eq), text.substr(eq + 1), std::string(), 0};
}

SceneDesc parseScene(const std::string& text, const std::string& sourceName,
                     const std::vector<Override>& overrides) {
  Context c;
  c.source = sourceName;
  toml::table root;
  try {
    root = toml::parse(text, sourceName);
  } catch (const toml::parse_error& e) {
    throw SceneError(sourceName, long(e.source().begin.line), "",
                     "TOML syntax: " + std::string(e.description()));
  }
  for (const Override& o : overrides)
    applyOverride(c, root, o, c.overridden);

  static const std::set<std::string> sections = {"simulation", "material", "wall_material", "grains",
                                                 "fill",       "walls",    "hopper",        "render",
                                                 "output",     "sweep"};
  for (auto&& [k, v] : root)
    if (!sections.count(std::string(k.str())))
      fail(c, lineOf(&v), std::string(k.str()),
           "unknown section (simulation, material, wall_material, grains, fill, walls, hopper, render, "
           "output, sweep)");

  SceneDesc scene;
  scene.path = sourceName;
  scene.name = std::filesystem::path(sourceName).stem().string();
  const std::filesystem::path sceneDir = std::filesystem::path(sourceName).parent_path();

  // [material]
  const toml::table* matTable = subTable(c, root, "material");
  Section mat(c, matTable, "material", matTable ? lineOf(matTable) : 1);
  scene.density = mat.number("density", Quantity::Density, 2500.0);
  mat.positive("density", scene.density);
  scene.diameter = mat.number("diameter", Quantity::Length);
  mat.positive("diameter", scene.diameter);
  InteractionParameters paper;  // the paper's constants: k_n = k_t = 500 N/m, mu = 0.5, l_c = 100 nm
  paper.cohesionRange = 100e-9;
  readInteraction(mat, scene.grainContacts, paper, false);
  mat.finish();

  // [wall_material]: defaults are the grains', without cohesion.
  const toml::table* wallTable = subTable(c, root, "wall_material");
  Section wmat(c, wallTable, "wall_material", wallTable ? lineOf(wallTable) : 1);
  readInteraction(wmat, scene.wallContacts, scene.grainContacts, true);
  wmat.finish();

  // [simulation]
  const toml::table* simTable = subTable(c, root, "simulation");
  Section sim(c, simTable, "simulation", simTable ? lineOf(simTable) : 1);
  scene.duration = sim.number("duration", Quantity::Time);
  sim.positive("duration", scene.duration);
  scene.gravity = sim.vector("gravity", Quantity::Acceleration, Vec3{0, 0, -9.81});
  const std::string integrator = sim.text("integrator", std::string("verlet"));
  if (!parseIntegrator(integrator, scene.integrator)) {
    std::string names;
    for (const auto& n : integratorNames())
      names += (names.empty() ? "" : ", ") + n;
    sim.error("integrator", "unknown integrator '" + integrator + "' (" + names + ")");
  }
  const std::int64_t seed = sim.integer("seed", 1);
  if (seed < 0) sim.error("seed", "must not be negative");
  scene.seed = std::uint64_t(seed);
  scene.skin = sim.number("skin", Quantity::Length, 0.0);
  sim.nonNegative("skin", scene.skin);
  scene.skinMax = sim.number("skin_max", Quantity::Length, -1.0);
  sim.nonNegative("skin_max", scene.skinMax);
  scene.skinTime = sim.number("skin_time", Quantity::Time, -1.0);
  sim.nonNegative("skin_time", scene.skinTime);
  scene.flightTime = sim.number("flight_time", Quantity::Time, -1.0);
  sim.nonNegative("flight_time", scene.flightTime);
  scene.startFrom = sim.text("start_from", std::string());
  scene.addGrains = sim.boolean("add_grains", false);
  if (!scene.startFrom.empty()) {
    std::filesystem::path p(scene.startFrom);
    if (p.is_relative() && !std::filesystem::exists(p)) p = sceneDir / p;
    if (!std::filesystem::exists(p)) sim.error("start_from", "no checkpoint file '" + scene.startFrom + "'");
    scene.startFrom = p.string();
    // Any other file is refused now (a sweep's every run is checked before the first); what the checkpoint
    // holds is checked against the scene when it is read, and named after this key (startFromOrigin).
    if (const std::string why = checkpointHeaderError(scene.startFrom); !why.empty())
      sim.error("start_from", why);
    scene.startFromOrigin = originOf(c, sim.lineOfKey("start_from"), "simulation.start_from");
  }
  const bool hasDt = sim.has("dt"), hasRatio = sim.has("dt_over_tc");
  if (hasDt && hasRatio) sim.error("dt_over_tc", "give either dt or dt_over_tc, not both");
  const double dt = sim.number("dt", Quantity::Time, 0.0);
  scene.maxDtOverTc = sim.number("max_dt_over_tc", Quantity::Dimensionless, 0.1);
  if (sim.has("max_dt_over_tc") && !(scene.maxDtOverTc > 0.0 && scene.maxDtOverTc <= 0.5))
    sim.error("max_dt_over_tc", "must be in (0, 0.5] (above t_c/2 a contact is not resolved at all)");
  const double ratio = sim.number("dt_over_tc", Quantity::Dimensionless, 0.02);
  if (hasDt) sim.positive("dt", dt);
  if (hasRatio) sim.positive("dt_over_tc", ratio);

  // [[grains]]
  int k = 0;
  std::vector<long> grainLines;
  for (const toml::table* t : tableArray(c, root, "grains")) {
    Section g(c, t, "grains[" + std::to_string(k++) + "]", lineOf(t));
    GrainDesc d;
    d.position = g.vector("position", Quantity::Length);
    d.velocity = g.vector("velocity", Quantity::Velocity, Vec3{});
    d.angularVelocity = g.vector("angular_velocity", Quantity::AngularVelocity, Vec3{});
    d.diameter = g.number("diameter", Quantity::Length, scene.diameter);
    g.positive("diameter", d.diameter);
    g.finish();
    scene.grains.push_back(d);
    grainLines.push_back(g.lineOfKey("position"));
  }
  std::size_t a, b;
  if (findOverlap(scene.grains, 0, a, b))
    fail(c, grainLines[b], "grains[" + std::to_string(b) + "].position",
         "grain overlaps grains[" + std::to_string(a) + "] (centres closer than the sum of the radii)");

  // [[walls]], before the fills, which may keep clear of them
  k = 0;
  for (const toml::table* t : tableArray(c, root, "walls")) {
    Section w(c, t, "walls[" + std::to_string(k++) + "]", lineOf(t));
    scene.walls.push_back(readWall(w, c, sceneDir));
  }

  // [hopper], before the fills, which keep clear of its walls too
  long hopperLine = 0, hopperGrainsLine = 0;
  if (const toml::table* hop = subTable(c, root, "hopper")) {
    Section h(c, hop, "hopper", lineOf(hop));
    hopperLine = lineOf(hop);
    HopperDesc& d = scene.hopper;
    d.enabled = true;
    d.diameter = h.number("diameter", Quantity::Length);
    h.positive("diameter", d.diameter);
    // The grains rain in inside the cylinder: it must hold one (the hopper's grains are the material's).
    if (!(d.diameter > scene.diameter))
      h.error("diameter",
              "must exceed the grain diameter " + show(scene.diameter) + " m, got " + show(d.diameter));
    d.aperture = h.number("aperture", Quantity::Length);
    h.positive("aperture", d.aperture);
    if (!(d.aperture < d.diameter)) h.error("aperture", "must be smaller than the hopper's diameter");
    const std::int64_t n = h.integer("grains", -1);
    if (n <= 0) h.error("grains", "missing or non-positive N_hop");
    d.grains = std::uint64_t(n);
    hopperGrainsLine = h.lineOfKey("grains");  // N_hop with the fills' grains: checked after them
    // Default height: the settled bed (packing fraction ~0.6) plus room to rain grains in.
    const double bed =
        double(d.grains) * sphereVolume(scene.diameter) / (0.6 * kPi * 0.25 * d.diameter * d.diameter);
    d.height = h.number("height", Quantity::Length, 1.3 * bed + 10.0 * scene.diameter);
    h.positive("height", d.height);
    if (d.height < bed + 5.0 * scene.diameter)
      h.error("height", "too low for N_hop grains and the rain region above them (at least " +
                            show(bed + 5.0 * scene.diameter) + " m)");
    d.rainRate = h.number("rain_rate", Quantity::Dimensionless, 0.0);
    h.nonNegative("rain_rate", d.rainRate);
    d.rainSpeed = h.number("rain_speed", Quantity::Velocity, 0.3);
    h.nonNegative("rain_speed", d.rainSpeed);
    const toml::node* open = hop->get("open_at");
    std::string why;
    double seconds = 0.0;
    if (open && open->is_string() && open->as_string()->get() == "settled") {
      h.text("open_at");
      d.openAt = -1.0;
    } else if (open && open->is_string() &&
               !parseQuantity(open->as_string()->get(), Quantity::Time, seconds, why)) {
      h.error("open_at", why + "; open_at is a time (\"20 ms\", or s) or \"settled\"");
    } else {
      d.openAt = h.number("open_at", Quantity::Time, -1.0);
      if (h.has("open_at")) h.nonNegative("open_at", d.openAt);
    }
    d.settledSpeed = h.number("settled_speed", Quantity::Velocity, 1e-3);
    h.positive("settled_speed", d.settledSpeed);
    d.sinkDepth = h.number("sink_depth", Quantity::Length, std::numeric_limits<double>::infinity());
    h.positive("sink_depth", d.sinkDepth);
    const std::int64_t batch = h.integer("batch", 8);
    if (batch < 1) h.error("batch", "must be at least 1 grain");
    d.batch = std::uint64_t(batch);
    d.measureEvery = h.number("measure_every", Quantity::Time, 1e-3);
    h.positive("measure_every", d.measureEvery);
    d.transient = h.number("transient", Quantity::Time, 0.0);
    h.nonNegative("transient", d.transient);
    h.finish();
  }

  // A resumed scene's checkpoint: its grains (which size the step, below) and its walls' states.
  World::SavedStart resumed;
  if (!scene.startFrom.empty()) {
    try {
      resumed = checkpointStart(scene.startFrom);
    } catch (const std::runtime_error& e) {
      sim.error("start_from", e.what());
    }
  }
  // The walls the grains start among: the scene's, and the hopper's as they stand before it opens; for
  // grains added to a checkpoint's (add_grains), the same walls as the checkpoint has them, moved, reshaped
  // (the hopper's opened base) or removed.
  std::vector<WallDesc> startWalls = scene.walls;
  if (scene.hopper.enabled)
    for (const WallGeometry& g : hopperWalls(scene.hopper, scene.diameter))
      startWalls.push_back({g, WallMotion{}, "", hopperLine});
  if (scene.addGrains && !scene.startFrom.empty()) {
    std::vector<WallKind> kinds;
    for (const WallDesc& w : startWalls)
      kinds.push_back(w.geometry.kind);
    if (const std::string why = World::wallsMismatch(resumed.walls, kinds); !why.empty())
      sim.error("start_from", scene.startFrom + ": " + why);
    for (std::size_t w = 0; w < startWalls.size(); ++w) {
      startWalls[w].geometry = resumed.walls[w].on(startWalls[w].geometry);
      startWalls[w].motion = WallMotion{};
      if (!resumed.walls[w].active) startWalls[w].motion.removeAt = 0.0;  // gone: no grain meets it
    }
  }
  // A start wall as an error message names it.
  auto startWallName = [&](std::size_t w) {
    if (w < scene.walls.size())
      return "walls[" + std::to_string(w) + "] (the " + wallKindName(scene.walls[w].geometry.kind) +
             " of line " + std::to_string(scene.walls[w].line) + ")";
    return std::string(w == scene.walls.size() ? "the hopper's cylinder"
                                               : "the hopper's base, its aperture plugged") +
           " ([hopper] of line " + std::to_string(hopperLine) + ")";
  };
  const WallClearance clearance(startWalls);

  // [[fill]]
  k = 0;
  std::vector<std::size_t> fillBegin;  // each fill's first grain
  std::vector<long> fillMinLines;
  for (const toml::table* t : tableArray(c, root, "fill")) {
    Section f(c, t, "fill[" + std::to_string(k) + "]", lineOf(t));
    FillDesc d;
    d.line = lineOf(t);
    fillMinLines.push_back(f.lineOfKey("min"));
    const std::string type = f.text("type");
    if (type == "lattice")
      d.kind = FillDesc::Kind::Lattice;
    else if (type == "random")
      d.kind = FillDesc::Kind::Random;
    else
      f.error("type", "unknown fill type '" + type + "' (lattice, random)");
    d.min = f.vector("min", Quantity::Length);
    d.max = f.vector("max", Quantity::Length);
    if (!(d.max.x > d.min.x && d.max.y > d.min.y && d.max.z > d.min.z))
      f.error("max", "every component must exceed min's");
    d.diameter = f.number("diameter", Quantity::Length, scene.diameter);
    f.positive("diameter", d.diameter);
    d.spread = f.number("diameter_spread", Quantity::Dimensionless, 0.0);
    if (!(d.spread >= 0.0 && d.spread < 1.0))
      f.error("diameter_spread", "must be in [0, 1), got " + show(d.spread));
    const double largest = d.largestDiameter();
    d.velocity = f.vector("velocity", Quantity::Velocity, Vec3{});
    d.clearOfWalls = f.boolean("clear_of_walls", false);
    if (d.kind == FillDesc::Kind::Lattice) {
      d.spacing = f.number("spacing", Quantity::Length, largest);
      f.positive("spacing", d.spacing);
      d.jitter = f.number("jitter", Quantity::Length, 0.0);
      f.nonNegative("jitter", d.jitter);
      d.allowOverlap = f.boolean("allow_overlap", false);
      if (!d.allowOverlap && d.spacing < largest * (1.0 - 1e-12))
        f.error("spacing",
                "lattice spacing " + show(d.spacing) + " m is below the " +
                    (d.spread > 0.0 ? "largest diameter " : "diameter ") + show(largest) +
                    " m: grains would overlap (set allow_overlap = true for a pre-compressed packing)");
      if (!d.allowOverlap && d.jitter > 0.0 && d.spacing - 2.0 * std::sqrt(3.0) * d.jitter < largest)
        f.error("jitter", "jitter would let neighbouring grains overlap");
    } else {
      const std::int64_t n = f.integer("count", -1);
      if (n < 0) f.error("count", "missing or negative grain count");
      d.count = std::size_t(n);
    }
    f.finish();
    const std::size_t before = scene.grains.size();
    fillBegin.push_back(before);
    std::string why;
    if (!expandFill(d, scene.seed, k, clearance, scene.grains, why))
      f.error(d.kind == FillDesc::Kind::Random ? "count" : "max", why);
    if (!(d.kind == FillDesc::Kind::Lattice && d.allowOverlap) && findOverlap(scene.grains, before, a, b))
      f.error("min", "filled grains overlap grains placed before this fill");
    scene.fills.push_back(d);
    ++k;
  }

  if (scene.hopper.enabled)
    if (const std::string why = grainLimit(double(scene.grains.size()) + double(scene.hopper.grains));
        !why.empty())
      fail(c, hopperGrainsLine, "hopper.grains", "with N_hop, the scene's " + why);

  // Where the scene gives grain i: an explicit grain's position, or its fill's min (line, key).
  auto grainKey = [&](std::size_t i) -> std::pair<long, std::string> {
    if (i < grainLines.size()) return {grainLines[i], "grains[" + std::to_string(i) + "].position"};
    const std::size_t f =
        std::size_t(std::upper_bound(fillBegin.begin(), fillBegin.end(), i) - fillBegin.begin()) - 1;
    return {fillMinLines[f], "fill[" + std::to_string(f) + "].min"};
  };

  // No grain may start with its centre behind a plane (on its solid side, more than a radius into it): a
  // plane's normal pointing away from the grains, or a fill's box reaching through it. A cylinder has grains
  // on either side, and a plate or a mesh two free sides, so only planes have a side that no grain can be on.
  for (std::size_t w = 0; w < scene.walls.size(); ++w) {
    const WallGeometry& g = startWalls[w].geometry;  // at the checkpoint's time for add_grains
    if (g.kind != WallKind::Plane || !(startWalls[w].motion.removeAt > 0.0)) continue;
    for (std::size_t i = 0; i < scene.grains.size(); ++i) {
      const Vec3& x = scene.grains[i].position;
      if (!(dot(x - (g.point + g.offset), g.axis) < 0.0)) continue;
      const std::string where = "centre (" + show(x.x) + ", " + show(x.y) + ", " + show(x.z) +
                                ") m is behind " + startWallName(w) + ", whose normal (" + show(g.axis.x) +
                                ", " + show(g.axis.y) + ", " + show(g.axis.z) + ") points to its free side";
      const auto [line, key] = grainKey(i);
      fail(c, line, key,
           i < grainLines.size() ? "the grain's " + where
                                 : "the box reaches behind a plane: a filled grain's " + where);
    }
  }

  // Nor may a filled grain start pressed into a wall of any kind (its box reaching into the wall): a fill is
  // laid in free space, and a grain straddling a wall would be thrown out at k_n times its overlap. A
  // lattice may press into the walls as far as it lets its grains press into each other (allow_overlap)
  // and leave its box (jitter, up to sqrt(3) jitter along a wall's normal).
  for (std::size_t f = 0; f < scene.fills.size(); ++f) {
    const FillDesc& d = scene.fills[f];
    if (d.clearOfWalls) continue;  // clear of them by construction (expandFill)
    const bool lattice = d.kind == FillDesc::Kind::Lattice;
    const double compression =
        lattice && d.allowOverlap ? std::max(0.0, d.largestDiameter() - d.spacing) : 0.0;
    const double allowed = compression + (lattice ? std::sqrt(3.0) * d.jitter : 0.0);
    const std::size_t end = f + 1 < fillBegin.size() ? fillBegin[f + 1] : scene.grains.size();
    std::size_t pressed = 0, wall = 0;
    double most = 0.0, diameter = 0.0;
    for (std::size_t i = fillBegin[f]; i < end; ++i) {
      const double r = 0.5 * scene.grains[i].diameter;
      std::size_t w;
      const double o = clearance.overlap(scene.grains[i].position, r, w);
      if (!(o > allowed + kWallTouchTolerance * r)) continue;
      ++pressed;
      if (o > most) most = o, wall = w, diameter = scene.grains[i].diameter;
    }
    if (pressed == 0) continue;
    std::ostringstream m;
    m << "the box reaches into " << startWallName(wall) << ": " << pressed << " of the fill's "
      << end - fillBegin[f] << " grains would start pressed into a wall, by up to " << show(most) << " m ("
      << show(most / diameter) << " of a diameter)";
    if (allowed > 0.0)
      m << ", more than the " << show(allowed) << " m the lattice allows (its grains' overlap "
        << show(compression) << " m and sqrt(3) times its jitter)";
    m << "; shrink the box, or set clear_of_walls = true to leave those grains out";
    fail(c, fillMinLines[f], "fill[" + std::to_string(f) + "].min", m.str());
  }

  // [[render]]
  k = 0;
  std::set<std::string> viewNames;
  for (const toml::table* t : tableArray(c, root, "render")) {
    Section r(c, t, "render[" + std::to_string(k) + "]", lineOf(t));
    RenderDesc v;
    v.line = lineOf(t);
    v.name = r.text("name", "view" + std::to_string(k));
    if (v.name.empty() || v.name.find('/') != std::string::npos || !viewNames.insert(v.name).second)
      r.error("name", "needs a unique name without '/'");
    const std::string color = r.text("color", std::string("contact_number"));
    if (color == "contact_number")
      v.color = ColorMode::ContactNumber;
    else if (color == "velocity_deviation")
      v.color = ColorMode::VelocityDeviation;
    else if (color == "speed")
      v.color = ColorMode::Speed;
    else if (color == "id")
      v.color = ColorMode::Id;
    else
      r.error("color", "unknown colouring '" + color + "' (contact_number, velocity_deviation, speed, id)");
    const Vec3 size = r.has("size") ? Vec3{} : Vec3{1024, 1024, 0};
    if (r.has("size")) {
      const toml::array* sz = t->get("size")->as_array();
      if (!sz || sz->size() != 2 || !sz->get(0)->is_integer() || !sz->get(1)->is_integer())
        r.error("size", "expected [width, height] in pixels");
      v.width = int(sz->get(0)->as_integer()->get());
      v.height = int(sz->get(1)->as_integer()->get());
      r.use("size");
    } else {
      v.width = int(size.x), v.height = int(size.y);
    }
    if (v.width < 16 || v.height < 16 || v.width > 8192 || v.height > 8192)
      r.error("size", "must be 16 to 8192 pixels");
    v.every = r.number("every", Quantity::Time, 0.0);
    r.nonNegative("every", v.every);
    const std::string projection = r.text("projection", std::string("orthographic"));
    if (projection != "orthographic" && projection != "perspective")
      r.error("projection", "unknown projection '" + projection + "' (orthographic, perspective)");
    v.camera.perspective = projection == "perspective";
    v.camera.target = r.vector("center", Quantity::Length, Vec3{0, 0, 0});
    v.camera.direction = r.vector("direction", Quantity::Dimensionless, Vec3{0, 1, 0});
    v.camera.up = r.vector("up", Quantity::Dimensionless, Vec3{0, 0, 1});
    if (!(norm(v.camera.direction) > 0) || !(norm(cross(v.camera.direction, v.camera.up)) > 0))
      r.error("direction", "direction must be non-zero and not parallel to up");
    const auto window = r.pair("window", Quantity::Length, {0.01, 0.01 * v.height / v.width});
    if (!(window.first > 0 && window.second > 0)) r.error("window", "width and height must be positive");
    v.camera.width = window.first;
    v.camera.height = window.second;
    const double fov = r.number("fov", Quantity::Dimensionless, 30.0);  // degrees
    if (!(fov > 0.0 && fov < 180.0))
      r.error("fov", "must be between 0 and 180 degrees (exclusive), got " + show(fov));
    v.camera.fovY = fov * kPi / 180.0;
    v.camera.distance = r.number("distance", Quantity::Length, 0.05);
    r.positive("distance", v.camera.distance);
    const std::string follow = r.text("follow", std::string("fixed"));
    if (follow != "fixed" && follow != "comoving")
      r.error("follow", "unknown camera motion '" + follow + "' (fixed, comoving)");
    v.comoving = follow == "comoving";
    v.comovingVz0 = r.number("vz0", Quantity::Velocity, 0.1);
    v.comovingStart = r.number("start", Quantity::Time, std::numeric_limits<double>::quiet_NaN());
    // Depths below the aperture, m: a slab never reaches a negative one, and the view would wait for it.
    v.depths = r.numbers("depths", Quantity::Length);
    for (double depth : v.depths)
      if (!(depth >= 0.0))
        r.error("depths", "a depth below the aperture must not be negative, got " + show(depth));
    std::sort(v.depths.begin(), v.depths.end());
    if (r.has("range")) {
      const auto range = r.pair("range", Quantity::Dimensionless, {0.0, 0.0});
      v.rangeMin = range.first;
      v.rangeMax = range.second;
      if (!(v.rangeMax > v.rangeMin)) r.error("range", "max must exceed min");
    }
    const std::string scaleName = r.text("scale", std::string("linear"));
    if (scaleName != "linear" && scaleName != "log") r.error("scale", "linear or log");
    v.logScale = scaleName == "log";
    if (v.logScale && r.has("range") && !(v.rangeMin > 0)) r.error("range", "a log scale needs min > 0");
    v.colorbar = r.boolean("colorbar", true);
    v.scalebar = r.boolean("scalebar", true);
    v.movie = r.boolean("movie", false);
    v.fps = r.number("fps", Quantity::Dimensionless, 25.0);
    r.positive("fps", v.fps);
    r.finish();
    scene.renders.push_back(v);
    ++k;
  }

  // [output]
  const toml::table* outTable = subTable(c, root, "output");
  Section out(c, outTable, "output", outTable ? lineOf(outTable) : 1);
  scene.output.every = out.number("every", Quantity::Time, 0.0);
  out.nonNegative("every", scene.output.every);
  scene.output.trajectory = out.boolean("trajectory", false);
  scene.output.wallForces = out.boolean("wall_forces", false);
  scene.output.directory = out.text("directory", std::string());
  scene.output.checkpointEvery = out.number("checkpoint_every", Quantity::Time, 0.0);
  out.nonNegative("checkpoint_every", scene.output.checkpointEvery);
  scene.output.snapshots = out.boolean("snapshots", false);
  scene.output.snapshotEvery = out.number("snapshot_every", Quantity::Time, 2e-4);
  out.positive("snapshot_every", scene.output.snapshotEvery);
  out.finish();

  // [[sweep]]: the values are checked where they are used, by loading the scene with each combination
  // (sweepPoints, then loadScene with its overrides).
  k = 0;
  std::set<std::string> swept;
  for (const toml::table* t : tableArray(c, root, "sweep")) {
    Section w(c, t, "sweep[" + std::to_string(k++) + "]", lineOf(t));
    SweepDesc d;
    const bool zipped = w.has("keys");
    if (zipped == w.has("key")) w.error("key", "give either key (one) or keys (several that move together)");
    if (zipped) {
      w.use("keys");
      const toml::array* keys = t->get("keys")->as_array();
      if (!keys || keys->empty()) w.error("keys", "expected a non-empty array of keys");
      for (const toml::node& e : *keys) {
        if (!e.is_string()) w.error("keys", "expected strings");
        d.keys.push_back(e.as_string()->get());
      }
    } else {
      d.keys.push_back(w.text("key"));
    }
    const std::string keyField = zipped ? "keys" : "key";
    for (const std::string& key : d.keys) {
      const auto dots = std::count(key.begin(), key.end(), '.');
      if ((dots != 1 && dots != 2) || key.rfind("sweep.", 0) == 0)
        w.error(keyField,
                "expected keys as --set names them (section.key or section.N.key), not one of [[sweep]]");
      if (!swept.insert(key).second) w.error(keyField, "'" + key + "' is swept twice");
    }
    w.use("values");
    const toml::node* values = t->get("values");
    if (!values || !values->as_array() || values->as_array()->empty())
      w.error("values", "expected a non-empty array of the values to run");
    d.line = w.lineOfKey("values");
    if (const auto set = c.overridden.find(w.keyName("values")); set != c.overridden.end()) {
      d.source = "--set " + set->second.text();
      d.line = 0;
    }
    std::set<std::string> labels;
    for (const toml::node& e : *values->as_array()) {
      // One value per key: with keys, each element is an array of as many values.
      std::vector<const toml::node*> step{&e};
      if (zipped) {
        const toml::array* tuple = e.as_array();
        if (!tuple || tuple->size() != d.keys.size())
          w.error("values", "each element must be an array of " + std::to_string(d.keys.size()) +
                                " values, one per key");
        step.clear();
        for (const toml::node& x : *tuple)
          step.push_back(&x);
      }
      std::vector<std::string> texts, shown;
      std::string label;
      for (std::size_t q = 0; q < step.size(); ++q) {
        std::string asText;
        if (!valueText(*step[q], asText))
          w.error("values", "expected numbers, strings, booleans or arrays of them");
        texts.push_back(asText);
        shown.push_back(step[q]->is_string() ? step[q]->as_string()->get() : asText);
        label += (q ? "," : "") + pathSafe(shown.back());
      }
      if (!labels.insert(label).second)
        w.error("values", "two values give the same run directory name '" + label + "'");
      d.values.push_back(texts);
      d.shown.push_back(shown);
    }
    w.finish();
    scene.sweeps.push_back(d);
  }

  // The time step, against the shortest contact of the lightest grains (shortestContact) that the scene can
  // form. The grains it starts with: a resumed checkpoint's (with their own masses, which it keeps), else its
  // own. Where these are all (no hopper raining in) their lightest, and a lone grain has only its wall
  // contact, as World sees them; otherwise the material's grains too, and pairs.
  std::size_t count = 0;
  double lightest = std::numeric_limits<double>::infinity();
  if (scene.startFrom.empty() || scene.addGrains) {
    count = scene.grains.size();
    for (const auto& g : scene.grains)
      lightest = std::min(lightest, scene.density * sphereVolume(g.diameter));
  }
  if (!scene.startFrom.empty()) {
    const Grains& from = resumed.grains;
    if (scene.addGrains) {
      // The scene's grains join the checkpoint's (an impactor into a settled bed): none may overlap one of
      // those (among themselves they were checked above, where a lattice may allow it).
      std::vector<GrainDesc> all;
      all.reserve(from.size() + scene.grains.size());
      for (std::size_t i = 0; i < from.size(); ++i)
        all.push_back({from.position[i], Vec3{}, Vec3{}, 2.0 * from.radius[i]});
      all.insert(all.end(), scene.grains.begin(), scene.grains.end());
      if (findOverlap(all, from.size(), a, b, false)) {
        const auto [line, key] = grainKey(b - from.size());  // the scene's grain; a is the checkpoint's
        const Vec3& p = from.position[a];
        fail(c, line, key,
             "a grain added to the checkpoint's (add_grains) overlaps its grain id " +
                 std::to_string(from.id[a]) + " at [" + show(p.x) + ", " + show(p.y) + ", " + show(p.z) +
                 "] m (centres closer than the sum of the radii)");
      }
    } else if (!scene.grains.empty()) {
      scene.warnings.emplace_back(
          "start_from_grains", describe(scene.startFromOrigin) + ": the scene's " +
                                   std::to_string(scene.grains.size()) +
                                   " grains ([[grains]] and [[fill]]) are not added: a run resumed from a " +
                                   "checkpoint starts with the checkpoint's grains alone (" +
                                   std::to_string(from.size()) + " of them; add_grains = true adds them)");
    }
    count += from.size();
    for (const double m : from.mass)
      lightest = std::min(lightest, m);
  }
  const bool grainsKnown = !scene.hopper.enabled && count > 0;
  if (!grainsKnown) lightest = std::min(lightest, scene.density * sphereVolume(scene.diameter));
  const bool hasWalls = !scene.walls.empty() || scene.hopper.enabled;
  const bool hasPairs = !grainsKnown || count >= 2;
  const ShortestContact shortest =
      shortestContact(scene.grainContacts, scene.wallContacts, lightest, hasPairs, hasWalls);
  const double tc = shortest.time;
  scene.dt = hasDt ? dt : ratio * tc;
  scene.dtOverTc = scene.dt / tc;
  if (scene.dt > scene.maxDtOverTc * tc * (1.0 + 1e-12)) {
    const std::string key = hasDt ? "dt" : "dt_over_tc";
    const std::string limit = scene.maxDtOverTc == 0.1 ? "t_c/10" : show(scene.maxDtOverTc) + " t_c";
    sim.error(key, "dt = " + show(scene.dt) + " s is above the limit " + limit + " = " +
                       show(scene.maxDtOverTc * tc) + " s (contact time t_c = " + show(tc) + " s" +
                       (shortest.againstWall ? " of a grain against a wall" : "") +
                       " for k_n = " + show(shortest.parameters->normalStiffness) +
                       " N/m, m_eff = " + show(shortest.effectiveMass) +
                       " kg, e = " + show(shortest.parameters->restitution) + ")");
  }
  // With friction, the tangential contact's bound (tangentialBound): the default step is lowered to it; a
  // step given (dt or dt_over_tc) above it runs, with a warning (SceneDesc::warnings). Above the bound
  // only sticking contacts go wrong; a head-on collision, or a gas, runs as exactly as below it.
  const bool halfStep = scene.integrator == Integrator::VerletHalfStep;
  const TangentialBound bound = tangentialBound(scene.grainContacts, scene.wallContacts, lightest, hasPairs,
                                                hasWalls, halfStep, scene.maxDtOverTc * tc);
  if (scene.dt > bound.dt * (1.0 + 1e-12)) {
    if (!hasDt && !hasRatio) {
      scene.dt = bound.dt;
      scene.dtOverTc = scene.dt / tc;
    } else {
      const InteractionParameters& p = *bound.parameters;
      const double m = bound.effectiveMass, ct = std::fabs(bound.dampingRate) * m / kContactPointCompliance;
      const double damping = std::fabs(bound.dampingRate) * scene.dt;  // e = 1: 0, not -0
      const double spring = bound.springRate * scene.dt * scene.dt;
      const std::string key = hasDt ? "dt" : "dt_over_tc";
      const ValueOrigin o = originOf(c, sim.lineOfKey(key), sim.keyName(key));  // as SceneError names it
      scene.warnings.emplace_back(
          "tangential_bound",
          describe(o) + ": dt = " + show(scene.dt) + " s is above the limit " + show(bound.dt) +
              " s = " + show(bound.dt / tc) + " t_c that friction sets (integrator '" +
              integratorName(scene.integrator) +
              "'): beyond it a sticking contact's tangential force grows from step to step (with twice the " +
              "feedback, for a bed's neighbours, by more than 1e-4 a step) and chatters at the Coulomb " +
              "limit; here a = 3.5 c_t dt / m_eff = " + show(damping) +
              " and b = 3.5 k_t dt^2 / m_eff = " + show(spring) + " (c_t = " + show(ct) +
              " kg/s, k_t = " + show(p.tangentialStiffness) + " N/m, m_eff = " + show(m) + " kg" +
              (bound.againstWall ? " of a grain against a wall" : "") + ", e = " + show(p.restitution) +
              "). Contacts that never stick, as in head-on collisions, are not affected; for beds, rolling " +
              "or oblique impacts lower it, or leave dt and dt_over_tc out (the default step, 0.02 t_c, is " +
              "lowered to the limit where it is above)");
    }
  }
  sim.finish();
  return scene;
}

SceneDesc loadScene(const std::string& path, const std::vector<Override>& overrides) {
  return parseScene(sceneText(path), path, overrides);
}

std::string sceneText(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw SceneError(path, 0, "", "is a directory, not a scene file");
  std::ifstream in(path);
  if (!in) throw SceneError(path, 0, "", "cannot open scene file");
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) throw SceneError(path, 0, "", "cannot read scene file");
  return text.str();
}

}  // namespace gd
