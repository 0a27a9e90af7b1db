#pragma once
/// What a plugin library includes to make its classes loadable.
///
///   class MyFlow final : public beeloop::IFlow { ... };
///   constexpr beeloop::ParamSpec kMyFlowParams[] = {
///       {"window_px", beeloop::ParamType::kInt, "px", "5", 3, 31, nullptr, "LK window side"},
///   };
///   BEELOOP_REGISTER_CLASS(beeloop::IFlow, MyFlow, "my_flow", "One-line summary", kMyFlowParams)
///
/// The macro may be used in any number of source files of one library; the
/// library then exports a single descriptor listing every registered class.

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iterator>
#include <type_traits>
#include <vector>

#include "beeloop/core/component.hpp"
#include "beeloop/core/controller.hpp"
#include "beeloop/core/environment.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/imu.hpp"
#include "beeloop/core/plant.hpp"
#include "beeloop/core/plugin_abi.hpp"
#include "beeloop/core/sensor.hpp"
#include "beeloop/core/version.hpp"

namespace beeloop::plugin_detail {

/// Classes registered in this library. Hidden visibility gives every plugin
/// library its own registry even though this is an inline function in a header
/// shared by all of them (otherwise the dynamic linker would merge them).
class __attribute__((visibility("hidden"))) Registry {
 public:
  static Registry& Get() {
    static Registry registry;
    return registry;
  }
  bool Add(const abi::ClassDescriptor& entry) {
    classes_.push_back(entry);
    descriptor_.classes = classes_.data();
    descriptor_.class_count = static_cast<std::uint32_t>(classes_.size());
    return true;
  }
  const abi::PluginDescriptor* descriptor() const { return &descriptor_; }

 private:
  Registry() = default;
  std::vector<abi::ClassDescriptor> classes_;
  abi::PluginDescriptor descriptor_{abi::kAbiVersion,
                                    sizeof(abi::PluginDescriptor),
                                    alignof(abi::PluginDescriptor),
                                    sizeof(abi::ClassDescriptor),
                                    kVersionString,
                                    abi::kCompilerId,
                                    abi::kStdlibId,
                                    nullptr,
                                    0};
};

template <typename T>
void* Create(char* error, std::size_t error_size) {
  try {
    // Cast to the common base first: the loader reads the pointer back as Component*.
    Component* component = new T();
    return component;
  } catch (const std::exception& e) {
    std::snprintf(error, error_size, "%s", e.what());
  } catch (...) {
    std::snprintf(error, error_size, "unknown exception");
  }
  return nullptr;
}

template <typename T>
void Destroy(void* instance) {
  delete static_cast<Component*>(instance);
}

template <std::size_t N>
constexpr std::uint32_t Count(const ParamSpec (&)[N]) {
  return static_cast<std::uint32_t>(N);
}

constexpr std::uint32_t Count(std::nullptr_t) { return 0; }
template <std::size_t N>
constexpr std::uint32_t Count(const std::array<ParamSpec, N>&) {
  return static_cast<std::uint32_t>(N);
}

template <std::size_t N>
constexpr const ParamSpec* Data(const ParamSpec (&params)[N]) {
  return params;
}
template <std::size_t N>
constexpr const ParamSpec* Data(const std::array<ParamSpec, N>& params) {
  return params.data();
}
constexpr const ParamSpec* Data(std::nullptr_t) { return nullptr; }

}  // namespace beeloop::plugin_detail

namespace beeloop {

/// One parameter array from several (a plugin's own and shared sets such as
/// kMcuCostParams), for BEELOOP_REGISTER_CLASS:
///   constexpr auto kParams = beeloop::JoinParams(kOwnParams, beeloop::kMcuCostParams);
template <std::size_t... N>
constexpr std::array<ParamSpec, (N + ...)> JoinParams(const ParamSpec (&... parts)[N]) {
  std::array<ParamSpec, (N + ...)> joined{};
  std::size_t i = 0;
  ((std::copy(std::begin(parts), std::end(parts), joined.begin() + static_cast<std::ptrdiff_t>(i)),
    i += N),
   ...);
  return joined;
}

}  // namespace beeloop

/// The one hook the loader looks up. Inline with C linkage: every source file
/// that includes this header emits it (`used`), and the linker keeps one.
extern "C" __attribute__((visibility("default"), used)) inline const beeloop::abi::PluginDescriptor*
beeloop_plugin_descriptor() {
  return beeloop::plugin_detail::Registry::Get().descriptor();
}

#define BEELOOP_CONCAT_INNER(a, b) a##b
#define BEELOOP_CONCAT(a, b) BEELOOP_CONCAT_INNER(a, b)

/// Register CLASS as an implementation of INTERFACE (beeloop::ISensor,
/// IImu, IFlow, IController, IPlant or IEnvironment) under the YAML name NAME, with
/// the parameter array PARAMS (a constexpr ParamSpec[]).
#define BEELOOP_REGISTER_CLASS(INTERFACE, CLASS, NAME, SUMMARY, PARAMS) \
  BEELOOP_REGISTER_CLASS_IMPL(INTERFACE, CLASS, NAME, SUMMARY, PARAMS, 0)

/// Same as BEELOOP_REGISTER_CLASS for a class that talks to hardware: any run
/// that loads it is paced to wall-clock time.
#define BEELOOP_REGISTER_HARDWARE_CLASS(INTERFACE, CLASS, NAME, SUMMARY, PARAMS) \
  BEELOOP_REGISTER_CLASS_IMPL(INTERFACE, CLASS, NAME, SUMMARY, PARAMS, 1)

#define BEELOOP_REGISTER_CLASS_IMPL(INTERFACE, CLASS, NAME, SUMMARY, PARAMS, REAL_TIME)       \
  /* If this fails: CLASS must derive publicly from INTERFACE (one of beeloop::ISensor, */    \
  /* IImu, IFlow, IController, IPlant, IEnvironment) and default-constructible.        */     \
  static_assert(std::is_base_of_v<beeloop::Component, INTERFACE> &&                           \
                    std::is_base_of_v<INTERFACE, CLASS> && !std::is_same_v<INTERFACE, CLASS>, \
                "BEELOOP_REGISTER_CLASS: " #CLASS " does not implement " #INTERFACE);         \
  static_assert(std::is_default_constructible_v<CLASS>,                                       \
                "BEELOOP_REGISTER_CLASS: " #CLASS " needs a default constructor");            \
  namespace {                                                                                 \
  [[maybe_unused]] const bool BEELOOP_CONCAT(beeloop_registered_, __LINE__) =                 \
      beeloop::plugin_detail::Registry::Get().Add(beeloop::abi::ClassDescriptor{              \
          INTERFACE::kSlot, NAME, SUMMARY, beeloop::plugin_detail::Data(PARAMS),              \
          beeloop::plugin_detail::Count(PARAMS), REAL_TIME,                                   \
          &beeloop::plugin_detail::Create<CLASS>, &beeloop::plugin_detail::Destroy<CLASS>});  \
  [[maybe_unused]] const auto BEELOOP_CONCAT(beeloop_hook_,                                   \
                                             __LINE__) = &beeloop_plugin_descriptor;          \
  static_assert(beeloop::abi::FitsClassIndex(INTERFACE::kSlot, NAME),                         \
                "BEELOOP_REGISTER_CLASS: the class name " #NAME " is too long");              \
  __attribute__((section("beeloop_class_index"), used,                                        \
                 aligned(8))) constexpr beeloop::abi::ClassIndexEntry                         \
      BEELOOP_CONCAT(beeloop_class_index_,                                                    \
                     __LINE__) = beeloop::abi::MakeClassIndexEntry(INTERFACE::kSlot, NAME);   \
  }
