// glTF binary reader (only what a single textured mesh needs) and texture loading.
#include "tools/sim/mesh.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include <Eigen/Geometry>

namespace headtrack::sim {
namespace {

using nlohmann::json;

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942;   // "BIN\0"

uint32_t read_u32(const std::vector<char>& d, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, d.data() + at, 4);
  return v;
}

struct Glb {
  json doc;
  std::vector<char> bin;
};

int component_size(int type) {
  switch (type) {
    case 5120: case 5121: return 1;  // byte, unsigned byte
    case 5122: case 5123: return 2;  // short, unsigned short
    case 5125: case 5126: return 4;  // unsigned int, float
    default: return 0;
  }
}

int type_count(const std::string& type) {
  if (type == "SCALAR") return 1;
  if (type == "VEC2") return 2;
  if (type == "VEC3") return 3;
  if (type == "VEC4") return 4;
  return 0;
}

// Reads an accessor as doubles, count x n values, checking every offset against the BIN chunk.
Result<std::vector<double>> read_accessor(const Glb& glb, int index, int n,
                                          const std::string& what) {
  const auto& accessors = glb.doc.at("accessors");
  if (index < 0 || index >= static_cast<int>(accessors.size()))
    return make_error(what + ": accessor " + std::to_string(index) + " does not exist");
  const json& acc = accessors[static_cast<size_t>(index)];
  const int ctype = acc.at("componentType").get<int>();
  const int csize = component_size(ctype);
  if (csize == 0 || type_count(acc.at("type").get<std::string>()) != n)
    return make_error(what + ": unsupported accessor type");
  const size_t count = acc.at("count").get<size_t>();
  // Normalised integer attributes (allowed for TEXCOORD_0) map to [0, 1] or [-1, 1].
  const bool normalized = acc.value("normalized", false);
  const json& view = glb.doc.at("bufferViews")[acc.at("bufferView").get<size_t>()];
  if (view.value("buffer", 0) != 0) return make_error(what + ": only buffer 0 is supported");
  const size_t stride =
      view.value("byteStride", static_cast<size_t>(csize) * static_cast<size_t>(n));
  const size_t base = view.value("byteOffset", size_t{0}) + acc.value("byteOffset", size_t{0});
  const size_t elem = static_cast<size_t>(csize) * static_cast<size_t>(n);
  if (count > 0 && base + (count - 1) * stride + elem > glb.bin.size())
    return make_error(what + ": accessor runs past the BIN chunk");
  std::vector<double> out(count * static_cast<size_t>(n));
  for (size_t i = 0; i < count; ++i) {
    const char* p = glb.bin.data() + base + i * stride;
    for (int k = 0; k < n; ++k) {
      const char* q = p + k * csize;
      double v = 0;
      switch (ctype) {
        case 5120: { int8_t x; std::memcpy(&x, q, 1); v = x; break; }
        case 5121: { uint8_t x; std::memcpy(&x, q, 1); v = x; break; }
        case 5122: { int16_t x; std::memcpy(&x, q, 2); v = x; break; }
        case 5123: { uint16_t x; std::memcpy(&x, q, 2); v = x; break; }
        case 5125: { uint32_t x; std::memcpy(&x, q, 4); v = x; break; }
        default: { float x; std::memcpy(&x, q, 4); v = x; break; }
      }
      if (normalized) {
        switch (ctype) {
          case 5120: v = std::max(v / 127.0, -1.0); break;
          case 5121: v /= 255.0; break;
          case 5122: v = std::max(v / 32767.0, -1.0); break;
          case 5123: v /= 65535.0; break;
          default: break;
        }
      }
      out[i * static_cast<size_t>(n) + static_cast<size_t>(k)] = v;
    }
  }
  return out;
}

Result<Glb> read_glb(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return make_error(file.string() + ": cannot open");
  std::vector<char> d((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (d.size() < 20 || read_u32(d, 0) != kGlbMagic)
    return make_error(file.string() + ": not a glTF binary (.glb) file");
  if (read_u32(d, 4) != 2) return make_error(file.string() + ": only glTF version 2 is supported");
  Glb glb;
  size_t at = 12;
  bool have_json = false;
  while (at + 8 <= d.size()) {
    const uint32_t len = read_u32(d, at);
    const uint32_t type = read_u32(d, at + 4);
    if (at + 8 + len > d.size()) return make_error(file.string() + ": truncated chunk");
    if (type == kChunkJson) {
      try {
        glb.doc = json::parse(d.begin() + static_cast<long>(at + 8),
                              d.begin() + static_cast<long>(at + 8 + len));
      } catch (const std::exception& e) {
        return make_error(file.string() + ": bad JSON chunk: " + e.what());
      }
      have_json = true;
    } else if (type == kChunkBin) {
      glb.bin.assign(d.begin() + static_cast<long>(at + 8),
                     d.begin() + static_cast<long>(at + 8 + len));
    }
    at += 8 + len;
  }
  if (!have_json) return make_error(file.string() + ": no JSON chunk");
  return glb;
}

// Node transform of the node that references mesh 0 (identity when none or no TRS given).
Eigen::Affine3d mesh_node_transform(const json& doc) {
  Eigen::Affine3d T = Eigen::Affine3d::Identity();
  if (!doc.contains("nodes")) return T;
  for (const auto& node : doc["nodes"]) {
    if (!node.contains("mesh") || node["mesh"].get<int>() != 0) continue;
    if (node.contains("matrix")) {
      Eigen::Matrix4d m;
      for (int i = 0; i < 16; ++i) m(i % 4, i / 4) = node["matrix"][static_cast<size_t>(i)];
      T.matrix() = m;
      return T;
    }
    if (node.contains("translation"))
      T.translate(Eigen::Vector3d(node["translation"][0], node["translation"][1],
                                  node["translation"][2]));
    if (node.contains("rotation"))  // glTF stores x, y, z, w
      T.rotate(Eigen::Quaterniond(node["rotation"][3], node["rotation"][0], node["rotation"][1],
                                  node["rotation"][2]));
    if (node.contains("scale"))
      T.scale(Eigen::Vector3d(node["scale"][0], node["scale"][1], node["scale"][2]));
    return T;
  }
  return T;
}

}  // namespace

void compute_normals(Mesh& mesh) {
  std::vector<Eigen::Vector3f> n(mesh.positions.size(), Eigen::Vector3f::Zero());
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f& a = mesh.positions[t[0]];
    const Eigen::Vector3f fn = (mesh.positions[t[1]] - a).cross(mesh.positions[t[2]] - a);
    for (uint32_t i : t) n[i] += fn;
  }
  for (auto& v : n) v.normalize();
  mesh.normals = std::move(n);
}

Result<Mesh> load_glb(const std::filesystem::path& file) {
  auto glb = read_glb(file);
  if (!glb) return glb.error();
  const std::string name = file.string();
  try {
    const json& prim = glb->doc.at("meshes").at(0).at("primitives").at(0);
    if (prim.value("mode", 4) != 4) return make_error(name + ": only triangle lists are supported");
    const json& attr = prim.at("attributes");
    if (!attr.contains("POSITION")) return make_error(name + ": mesh has no POSITION attribute");
    auto pos = read_accessor(*glb, attr["POSITION"].get<int>(), 3, name + " POSITION");
    if (!pos) return pos.error();
    const size_t nv = pos->size() / 3;
    Mesh mesh;
    const Eigen::Affine3d T = mesh_node_transform(glb->doc);
    const Eigen::Matrix3d Rn = T.linear().inverse().transpose();
    mesh.positions.resize(nv);
    for (size_t i = 0; i < nv; ++i)
      mesh.positions[i] = (T * Eigen::Vector3d((*pos)[3 * i], (*pos)[3 * i + 1], (*pos)[3 * i + 2]))
                              .cast<float>();
    if (attr.contains("TEXCOORD_0")) {
      auto uv = read_accessor(*glb, attr["TEXCOORD_0"].get<int>(), 2, name + " TEXCOORD_0");
      if (!uv) return uv.error();
      if (uv->size() != 2 * nv) return make_error(name + ": TEXCOORD_0 count differs from POSITION");
      mesh.uvs.resize(nv);
      for (size_t i = 0; i < nv; ++i)
        mesh.uvs[i] = Eigen::Vector2f(static_cast<float>((*uv)[2 * i]),
                                      static_cast<float>((*uv)[2 * i + 1]));
    } else {
      mesh.uvs.assign(nv, Eigen::Vector2f::Zero());
    }
    if (prim.contains("indices")) {
      auto idx = read_accessor(*glb, prim["indices"].get<int>(), 1, name + " indices");
      if (!idx) return idx.error();
      if (idx->size() % 3 != 0) return make_error(name + ": index count is not a multiple of 3");
      for (size_t i = 0; i < idx->size(); i += 3) {
        std::array<uint32_t, 3> t{static_cast<uint32_t>((*idx)[i]),
                                  static_cast<uint32_t>((*idx)[i + 1]),
                                  static_cast<uint32_t>((*idx)[i + 2])};
        if (t[0] >= nv || t[1] >= nv || t[2] >= nv)
          return make_error(name + ": index out of range at triangle " + std::to_string(i / 3));
        mesh.triangles.push_back(t);
      }
    } else {
      for (uint32_t i = 0; i + 2 < nv; i += 3) mesh.triangles.push_back({i, i + 1, i + 2});
    }
    if (attr.contains("NORMAL")) {
      auto nrm = read_accessor(*glb, attr["NORMAL"].get<int>(), 3, name + " NORMAL");
      if (!nrm) return nrm.error();
      if (nrm->size() != 3 * nv) return make_error(name + ": NORMAL count differs from POSITION");
      mesh.normals.resize(nv);
      for (size_t i = 0; i < nv; ++i)
        mesh.normals[i] =
            (Rn * Eigen::Vector3d((*nrm)[3 * i], (*nrm)[3 * i + 1], (*nrm)[3 * i + 2]))
                .normalized()
                .cast<float>();
    } else {
      compute_normals(mesh);
    }
    if (mesh.triangles.empty()) return make_error(name + ": mesh has no triangles");
    return mesh;
  } catch (const std::exception& e) {
    return make_error(name + ": malformed glTF: " + e.what());
  }
}

Result<Texture> load_texture(const std::filesystem::path& file) {
  cv::Mat img = cv::imread(file.string(), cv::IMREAD_COLOR);
  if (img.empty()) return make_error(file.string() + ": cannot read texture image");
  if (img.cols < 2 || img.rows < 2) return make_error(file.string() + ": texture smaller than 2x2");
  Texture tex;
  cv::cvtColor(img, tex.image, cv::COLOR_BGR2GRAY);
  return tex;
}

Texture Texture::from_albedo(const cv::Mat& albedo) {
  Texture t;
  albedo.convertTo(t.image, CV_8U, 255.0);  // saturating, rounds to nearest
  return t;
}

}  // namespace headtrack::sim
