#include "pipeline/viewer_page.h"

#include <cstdio>
#include <filesystem>
#include <sstream>

#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

namespace {

std::string Base64(const std::string& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const unsigned b0 = static_cast<unsigned char>(bytes[i]);
    const unsigned b1 = i + 1 < bytes.size() ? static_cast<unsigned char>(bytes[i + 1]) : 0;
    const unsigned b2 = i + 2 < bytes.size() ? static_cast<unsigned char>(bytes[i + 2]) : 0;
    const unsigned triple = (b0 << 16) | (b1 << 8) | b2;
    out += kAlphabet[(triple >> 18) & 63];
    out += kAlphabet[(triple >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(triple >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[triple & 63] : '=';
  }
  return out;
}

std::string CamerasJs(const ViewerContent& content) {
  std::ostringstream js;
  js.precision(17);
  js << "window.NERF_FRUSTUM_DEPTH = " << content.frustum_depth << ";\nwindow.NERF_CAMERAS = [\n";
  for (const ViewerCamera& camera : content.cameras) {
    js << " {m: [";
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) js << (r || c ? ", " : "") << camera.camera_to_world(r, c);
    }
    const PinholeCamera& k = camera.intrinsics;
    js << "], w: " << k.width << ", h: " << k.height << ", fx: " << k.fx << ", fy: " << k.fy << ", cx: " << k.cx
       << ", cy: " << k.cy << "},\n";
  }
  js << "];\n";
  return js.str();
}

const char* kPage = R"HTML(<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>nerf viewer</title>
<style>
body { margin: 0; overflow: hidden; background: #202020; font: 13px sans-serif; color: #ddd; }
#panel { position: absolute; top: 8px; left: 8px; background: rgba(0, 0, 0, 0.6); padding: 6px 10px; border-radius: 4px; }
#panel label { margin-right: 10px; }
body.silhouette #panel { display: none; }
</style></head>
<body>
<div id="panel"><div id="status">loading</div>
<label><input type="checkbox" id="show_mesh" checked> mesh</label>
<label><input type="checkbox" id="show_points"> points</label>
<label><input type="checkbox" id="show_cameras" checked> cameras</label>
<div>drag: orbit, wheel: zoom, right drag: pan</div></div>
<script src="lib/three.min.js"></script>
<script src="lib/OrbitControls.js"></script>
<script src="lib/PLYLoader.js"></script>
<script src="data_cameras.js"></script>
<script src="data_mesh.js"></script>
<script src="data_points.js"></script>
<script>
// Not `status`: a global of that name is the window's status text.
var statusLine = document.getElementById('status');
function fail(message) { statusLine.textContent = 'error: ' + message; document.title = 'error'; console.error(message); }
window.onerror = function (message) { fail(message); };
function bytes(base64) {
  var text = atob(base64), out = new Uint8Array(text.length);
  for (var i = 0; i < text.length; ++i) out[i] = text.charCodeAt(i);
  return out.buffer;
}
function matrix(c) { return new THREE.Matrix4().set.apply(new THREE.Matrix4(), c.m); }
// The mesh and the points from their PLY bytes, into parts; their boxes into bounds.
function addGeometry(parts, bounds, summary) {
  var loader = new THREE.PLYLoader();
  if (window.NERF_MESH_PLY) {
    var geometry = loader.parse(bytes(window.NERF_MESH_PLY));
    parts.mesh = new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({vertexColors: THREE.VertexColors, side: THREE.DoubleSide}));
    geometry.computeBoundingBox();
    bounds.union(geometry.boundingBox);
    summary.push('mesh ' + (geometry.index ? geometry.index.count / 3 : geometry.attributes.position.count / 3) + ' triangles');
  }
  if (window.NERF_POINTS_PLY) {
    var cloud = loader.parse(bytes(window.NERF_POINTS_PLY));
    parts.points = new THREE.Points(cloud, new THREE.PointsMaterial({size: 2, sizeAttenuation: false, vertexColors: THREE.VertexColors}));
    cloud.computeBoundingBox();
    bounds.union(cloud.boundingBox);
    summary.push(cloud.attributes.position.count + ' points');
  }
}
// Each camera as a frustum of lines, NERF_FRUSTUM_DEPTH deep.
function addCameras(cameras, parts, bounds, summary) {
  var lines = [], d = window.NERF_FRUSTUM_DEPTH;
  cameras.forEach(function (c) {
    var m = matrix(c);
    var apex = new THREE.Vector3().setFromMatrixPosition(m);
    var corners = [[0, 0], [c.w, 0], [c.w, c.h], [0, c.h]].map(function (uv) {
      return new THREE.Vector3((uv[0] - c.cx) / c.fx * d, -(uv[1] - c.cy) / c.fy * d, -d).applyMatrix4(m);
    });
    for (var k = 0; k < 4; ++k) lines.push(apex, corners[k], corners[k], corners[(k + 1) % 4]);
    bounds.expandByPoint(apex);
  });
  if (!lines.length) return;
  parts.cameras = new THREE.LineSegments(new THREE.BufferGeometry().setFromPoints(lines),
                                         new THREE.LineBasicMaterial({color: 0xffcc00}));
  summary.push(cameras.length + ' cameras');
}
// The view starts at the first training camera, orbiting the point ahead of it nearest the middle.
function startCamera(first, bounds, renderer) {
  var m = matrix(first);
  var size = bounds.getSize(new THREE.Vector3()).length() || 1;
  var camera = new THREE.PerspectiveCamera(2 * Math.atan(first.h / 2 / first.fy) * 180 / Math.PI,
                                           window.innerWidth / window.innerHeight, size * 1e-3, size * 100);
  camera.position.setFromMatrixPosition(m);
  camera.quaternion.setFromRotationMatrix(m);
  camera.up.set(m.elements[4], m.elements[5], m.elements[6]);  // the camera's own y axis: no roll
  var forward = new THREE.Vector3(-m.elements[8], -m.elements[9], -m.elements[10]);
  var centre = bounds.getCenter(new THREE.Vector3());
  var distance = Math.max(size * 0.05, centre.clone().sub(camera.position).dot(forward));
  var controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.target.copy(camera.position).addScaledVector(forward, distance);
  controls.update();
  return {camera: camera, controls: controls};
}
// The toggles, the controls and the window's size redraw the scene.
function wire(parts, scene, view, renderer, silhouette) {
  function show(name, on) { if (parts[name]) { if (on) scene.add(parts[name]); else scene.remove(parts[name]); } }
  function render() { renderer.render(scene, view.camera); }
  ['mesh', 'points', 'cameras'].forEach(function (name) {
    var box = document.getElementById('show_' + name);
    if (!parts[name]) { box.disabled = true; box.checked = false; }
    if (name === 'points' && !parts.mesh) box.checked = true;
    if (silhouette) box.checked = name === 'mesh';
    show(name, box.checked);
    box.addEventListener('change', function () { show(name, box.checked); render(); });
  });
  view.controls.addEventListener('change', render);
  window.addEventListener('resize', function () {
    view.camera.aspect = window.innerWidth / window.innerHeight;
    view.camera.updateProjectionMatrix();
    renderer.setSize(window.innerWidth, window.innerHeight);
    render();
  });
  render();
}
function main() {
  var silhouette = location.hash === '#silhouette';
  if (silhouette) document.body.className = 'silhouette';
  var renderer = new THREE.WebGLRenderer({antialias: !silhouette, preserveDrawingBuffer: true});
  renderer.setPixelRatio(1);
  renderer.setSize(window.innerWidth, window.innerHeight);
  renderer.setClearColor(silhouette ? 0xff00ff : 0x202020);
  document.body.appendChild(renderer.domElement);
  var parts = {}, bounds = new THREE.Box3(), summary = [];
  var cameras = window.NERF_CAMERAS || [];
  addGeometry(parts, bounds, summary);
  addCameras(cameras, parts, bounds, summary);
  if (!cameras.length) { fail('no cameras'); return; }
  wire(parts, new THREE.Scene(), startCamera(cameras[0], bounds, renderer), renderer, silhouette);
  statusLine.textContent = 'ok: ' + summary.join(', ');
  document.title = 'nerf viewer: ' + summary.join(', ');
}
main();
</script>
</body></html>
)HTML";

}  // namespace

std::string ThreeJsDir() { return "/usr/share/javascript/three"; }

void WriteViewerPage(const std::string& dir, const ViewerContent& content) {
  const fs::path three(ThreeJsDir());
  const std::vector<std::pair<fs::path, std::string>> libraries = {
      {three / "three.min.js", "three.min.js"},
      {three / "examples" / "js" / "controls" / "OrbitControls.js", "OrbitControls.js"},
      {three / "examples" / "js" / "loaders" / "PLYLoader.js", "PLYLoader.js"}};
  for (const auto& [source, name] : libraries) {
    CheckInput(fs::exists(source), source.string(),
               "three.js is not installed; install it with: apt-get install libjs-three");
  }
  fs::create_directories(fs::path(dir) / "lib");
  for (const auto& [source, name] : libraries) {
    WriteStringAtomically((fs::path(dir) / "lib" / name).string(), ReadFileToString(source.string()));
  }
  auto embed = [&](const std::string& variable, const std::string& ply, const std::string& name) {
    const std::string js =
        ply.empty() ? "" : StrCat("window.", variable, " = \"", Base64(ReadFileToString(ply)), "\";\n");
    WriteStringAtomically((fs::path(dir) / name).string(), js);
  };
  embed("NERF_MESH_PLY", content.mesh_ply, "data_mesh.js");
  embed("NERF_POINTS_PLY", content.points_ply, "data_points.js");
  WriteStringAtomically((fs::path(dir) / "data_cameras.js").string(), CamerasJs(content));
  WriteStringAtomically((fs::path(dir) / "index.html").string(), kPage);
}

}  // namespace nerf
