// visreuse-vulkan-vectors FILE [--device INDEX|NAME]: runs the shared resampling test vectors
// (tests/vectors/) through this backend's GLSL resampling code (shaders/vectors.comp, which calls
// the seams of restir_common.glsl) and prints what it computed, one JSON result per case, in the
// shape of visreuse-embree-vectors.
#include <cstring>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "albedo_upload.h"
#include "vectors.spv.h"
#include "vk_context.h"

using namespace vr;
using json = nlohmann::json;

namespace {

const int kMaxCandidates = 17;   // MAX_CANDIDATES of restir_common.glsl
const int kOutFloats = 8;

float misMode(const std::string& s) {   // MIS_* of restir_common.glsl
  if (s == "balance") return 0;
  if (s == "pairwise") return 1;
  if (s == "1/M") return 2;
  throw std::invalid_argument("unknown mis " + s);
}

float combineMode(const std::string& s) {   // COMBINE_* of restir_common.glsl
  if (s == "wis") return 2;
  if (s == "selected") return 1;
  throw std::invalid_argument("unknown combine " + s);
}

// An albedo file (tests/vectors/albedo.json) as a scene: its textures, one one-triangle mesh per
// case; packed by the frame loop's own packAlbedo. An emitter file: its textures alone.
SceneData albedoScene(const json& doc) {
  SceneData scene;
  const bool emitterFile = doc.value("kind", "") == "emitters";
  for (const json& t : doc.value("textures", json::array())) scene.textures.push_back(vectorTexture(t));
  if (emitterFile) return scene;
  for (const json& c : doc.at("cases")) {
    MeshData m;
    if (!c.at("corner_albedo").is_null())
      for (const json& corner : c.at("corner_albedo"))
        for (const json& x : corner) m.cornerAlbedo.push_back(x.get<float>());
    if (!c.at("uvs").is_null())
      for (const json& corner : c.at("uvs"))
        for (const json& x : corner) m.uvs.push_back(x.get<float>());
    m.albedoTexture = c.at("texture").is_null() ? -1 : c.at("texture").get<int>();
    scene.meshes.push_back(m);
  }
  return scene;
}

// The layout vectors.comp reads: count, offsets, then the records.
std::vector<float> pack(const json& cases) {
  const size_t count = cases.size();
  std::vector<float> v(1 + count, 0.0f);
  v[0] = float(count);
  for (size_t c = 0; c < count; ++c) {
    const json& k = cases[c];
    v[1 + c] = float(v.size());
    auto push = [&](float x) { v.push_back(x); };
    if (k.at("kind") == "albedo") {
      push(2); push(float(c)); push(k.at("barycentrics")[1].get<float>()); push(k.at("barycentrics")[2].get<float>());
      for (int j = 0; j < 3; ++j) push(k.at("albedo")[j].get<float>());
      push(float(cases.size()));   // one mesh per case
      continue;
    }
    if (k.at("kind") == "initial") {
      const auto pHat = k.at("p_hat").get<std::vector<float>>();
      const auto pSrc = k.at("p_src").get<std::vector<float>>();
      const auto u = k.at("random").get<std::vector<float>>();
      push(1); push(float(pHat.size())); push(0); push(0);
      for (float x : pHat) push(x);
      for (float x : pSrc) push(x);
      for (float x : u) push(x);
      continue;
    }
    const json& cands = k.at("candidates");
    const int n = int(cands.size());
    if (n < 1 || n > kMaxCandidates) throw std::invalid_argument("candidate count out of range");
    push(0); push(float(n)); push(misMode(k.at("mis"))); push(combineMode(k.at("combine")));
    for (const json& r : cands) {
      push(float(r.at("sample").get<int>()));
      push(r.at("W").get<float>());
      push(r.at("M").get<float>());
      push(r.at("vbar").get<float>());
      for (int j = 0; j < 3; ++j) push(r.at("C")[j].get<float>());
    }
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) push(k.at("targets")[i][j].get<float>());
    for (int i = 0; i < n; ++i) push(k.at("random")[i].get<float>());
  }
  if (v.size() >= (1u << 24)) throw std::invalid_argument("too many vectors for float offsets");
  return v;
}

// tests/vectors/emitters.json in the same layout (vectors.comp's emitter cases): each case's kind,
// the texel table's offset, its emitter record and its direction or (u, v); the table at the end.
std::vector<float> packEmitters(const json& doc) {
  const json& cases = doc.at("cases");
  const size_t count = cases.size();
  std::vector<float> v(1 + count, 0.0f);
  v[0] = float(count);
  std::vector<size_t> baseSlots;
  for (size_t c = 0; c < count; ++c) {
    const json& k = cases[c];
    v[1 + c] = float(v.size());
    const std::string kind = k.at("kind");
    v.push_back(kind == "shaping" ? 10.0f
                : kind == "dome"   ? 11.0f
                : kind == "textured" ? 13.0f
                : kind == "sphere"   ? 14.0f
                                     : 12.0f);
    baseSlots.push_back(v.size());
    v.push_back(0.0f);
    for (const json& x : doc.at("records").at(k.at("emitter").get<size_t>())) v.push_back(x.get<float>());
    if (kind == "sphere") {
      for (int j = 0; j < 3; ++j) v.push_back(k.at("x")[j].get<float>());
      v.push_back(k.at("u").get<float>());
      v.push_back(k.at("v").get<float>());
      v.push_back(k.at("sampled").get<bool>() ? 1.0f : 0.0f);
    } else if (kind == "dome" || kind == "textured") {
      v.push_back(k.at("u").get<float>());
      v.push_back(k.at("v").get<float>());
    } else {
      for (int j = 0; j < 3; ++j) v.push_back(k.at("dir")[j].get<float>());
    }
  }
  const float base = float(v.size());
  for (size_t slot : baseSlots) v[slot] = base;
  for (const json& t : doc.at("texels"))
    for (const json& x : t) v.push_back(x.get<float>());
  if (v.size() >= (1u << 24)) throw std::invalid_argument("too many vectors for float offsets");
  return v;
}

std::vector<float> runOnDevice(VulkanContext& vk, const std::vector<float>& in, const std::vector<float>& albedo,
                               size_t count) {
  VkDevice dev = vk.device;
  const VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  Buffer bin = vk.createBuffer(in.size() * 4, storage, true);
  Buffer bout = vk.createBuffer(std::max<size_t>(1, count) * kOutFloats * 4, storage, true);
  std::memcpy(bin.mapped, in.data(), in.size() * 4);
  Buffer balbedo = vk.createBuffer(albedo.size() * 4, storage, true);   // binding ALBEDO_BINDING
  std::memcpy(balbedo.mapped, albedo.data(), albedo.size() * 4);

  VkDescriptorSetLayoutBinding bindings[3] = {};
  for (int b = 0; b < 3; ++b) {
    bindings[b].binding = uint32_t(18 + b);
    bindings[b].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    bindings[b].descriptorCount = 1;
    bindings[b].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
  }
  VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  li.bindingCount = 3;
  li.pBindings = bindings;
  VkDescriptorSetLayout setLayout;
  check(vkCreateDescriptorSetLayout(dev, &li, nullptr, &setLayout), "vkCreateDescriptorSetLayout");
  VkPipelineLayoutCreateInfo pli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  pli.setLayoutCount = 1;
  pli.pSetLayouts = &setLayout;
  VkPipelineLayout layout;
  check(vkCreatePipelineLayout(dev, &pli, nullptr, &layout), "vkCreatePipelineLayout");
  VkShaderModule mod = vk.shaderModule(vectors_spv, sizeof(vectors_spv));
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  ci.stage.module = mod;
  ci.stage.pName = "main";
  ci.layout = layout;
  VkPipeline pipeline;
  VkResult res = vkCreateComputePipelines(dev, VK_NULL_HANDLE, 1, &ci, nullptr, &pipeline);
  vkDestroyShaderModule(dev, mod, nullptr);
  check(res, "vkCreateComputePipelines (vectors)");

  VkDescriptorPoolSize poolSize{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 3};
  VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dpi.maxSets = 1;
  dpi.poolSizeCount = 1;
  dpi.pPoolSizes = &poolSize;
  VkDescriptorPool pool;
  check(vkCreateDescriptorPool(dev, &dpi, nullptr, &pool), "vkCreateDescriptorPool");
  VkDescriptorSetAllocateInfo dai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  dai.descriptorPool = pool;
  dai.descriptorSetCount = 1;
  dai.pSetLayouts = &setLayout;
  VkDescriptorSet set;
  check(vkAllocateDescriptorSets(dev, &dai, &set), "vkAllocateDescriptorSets");
  VkDescriptorBufferInfo infos[3] = {
      {bin.buffer, 0, VK_WHOLE_SIZE}, {bout.buffer, 0, VK_WHOLE_SIZE}, {balbedo.buffer, 0, VK_WHOLE_SIZE}};
  VkWriteDescriptorSet writes[3] = {};
  for (int b = 0; b < 3; ++b) {
    writes[b].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
    writes[b].dstSet = set;
    writes[b].dstBinding = uint32_t(18 + b);
    writes[b].descriptorCount = 1;
    writes[b].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[b].pBufferInfo = &infos[b];
  }
  vkUpdateDescriptorSets(dev, 3, writes, 0, nullptr);

  VkCommandPoolCreateInfo cpi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  cpi.queueFamilyIndex = vk.queueFamily;
  VkCommandPool cmdPool;
  check(vkCreateCommandPool(dev, &cpi, nullptr, &cmdPool), "vkCreateCommandPool");
  VkCommandBufferAllocateInfo cai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  cai.commandPool = cmdPool;
  cai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  cai.commandBufferCount = 1;
  VkCommandBuffer cmd;
  check(vkAllocateCommandBuffers(dev, &cai, &cmd), "vkAllocateCommandBuffers");
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  check(vkBeginCommandBuffer(cmd, &bi), "vkBeginCommandBuffer");
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline);
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, layout, 0, 1, &set, 0, nullptr);
  if (count > 0) vkCmdDispatch(cmd, uint32_t(count), 1, 1);
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0,
                       nullptr, 0, nullptr);
  check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  check(vkQueueSubmit(vk.queue, 1, &si, VK_NULL_HANDLE), "vkQueueSubmit");
  check(vkQueueWaitIdle(vk.queue), "vkQueueWaitIdle");

  std::vector<float> out(count * kOutFloats);
  std::memcpy(out.data(), bout.mapped, out.size() * 4);
  vkDestroyCommandPool(dev, cmdPool, nullptr);
  vkDestroyDescriptorPool(dev, pool, nullptr);
  vkDestroyPipeline(dev, pipeline, nullptr);
  vkDestroyPipelineLayout(dev, layout, nullptr);
  vkDestroyDescriptorSetLayout(dev, setLayout, nullptr);
  vk.destroy(bin);
  vk.destroy(bout);
  vk.destroy(balbedo);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string file, device;
  bool bad = false;
  for (int a = 1; a < argc; ++a) {
    std::string s = argv[a];
    if (s == "--device" && a + 1 < argc) device = argv[++a];
    else if (file.empty() && s.rfind("--", 0) != 0) file = s;
    else bad = true;
  }
  if (bad || file.empty()) {
    std::cerr << "usage: visreuse-vulkan-vectors FILE.json [--device INDEX|NAME]\n";
    return 2;
  }
  try {
    std::ifstream in(file);
    const json doc = json::parse(in);
    const json& cases = doc.at("cases");
    const bool emitterFile = doc.value("kind", "") == "emitters";
    const std::vector<float> packed = emitterFile ? packEmitters(doc) : pack(cases);
    std::vector<float> out;
    {
      VulkanContext vk(device, false);
      const bool albedo = doc.value("kind", "") == "albedo" || emitterFile;
      out = runOnDevice(vk, packed, albedo ? packAlbedo(albedoScene(doc)) : std::vector<float>{0.0f}, cases.size());
      vk.releaseDevice();
    }
    json results = json::array();
    for (size_t c = 0; c < cases.size(); ++c) {
      const float* o = &out[c * kOutFloats];
      json r;
      if (cases[c].at("kind") == "albedo") {
        r["rgb"] = {o[0], o[1], o[2]};
        results.push_back(r);
        continue;
      }
      if (emitterFile) {
        if (cases[c].at("kind") == "dome")
          results.push_back({{"dir", {o[0], o[1], o[2]}}, {"radiance", {o[3], o[4], o[5]}}, {"pdf", o[6]}});
        else if (cases[c].at("kind") == "sphere")
          results.push_back({{"point", {o[0], o[1], o[2]}}, {"pdf", o[3]}});
        else
          results.push_back({o[0], o[1], o[2]});
        continue;
      }
      r["selected"] = int(o[0]);
      if (cases[c].at("kind") == "initial") {
        r["weight_sum"] = o[1];
        r["W"] = o[2];
      } else {
        r["sample"] = int(o[1]);
        r["W"] = o[2];
        r["M"] = o[3];
        r["vbar"] = o[4];
        r["C"] = {o[5], o[6], o[7]};
      }
      results.push_back(r);
    }
    std::cout << results.dump() << "\n";
  } catch (const std::exception& e) {
    std::cerr << "visreuse-vulkan-vectors: " << e.what() << "\n";
    return 4;
  }
  return 0;
}
