#include "model/feature_cache.h"

namespace wtmvs::model {

int64_t FeatureBytes(const ViewFeatures& features) {
  int64_t bytes = 0;
  for (const torch::Tensor& f : features) bytes += f.numel() * static_cast<int64_t>(f.element_size());
  return bytes;
}

ViewFeatures FeatureCache::Find(const std::string& key) {
  const auto it = index_.find(key);
  if (it == index_.end()) {
    ++misses_;
    return {};
  }
  ++hits_;
  entries_.splice(entries_.begin(), entries_, it->second);
  return it->second->second;
}

void FeatureCache::Insert(const std::string& key, ViewFeatures features) {
  const int64_t bytes = FeatureBytes(features);
  if (bytes > max_bytes_) return;
  const auto it = index_.find(key);
  if (it != index_.end()) {
    bytes_ -= FeatureBytes(it->second->second);
    entries_.erase(it->second);
    index_.erase(it);
  }
  entries_.emplace_front(key, std::move(features));
  index_[key] = entries_.begin();
  bytes_ += bytes;
  while (bytes_ > max_bytes_) {
    bytes_ -= FeatureBytes(entries_.back().second);
    index_.erase(entries_.back().first);
    entries_.pop_back();
  }
}

}  // namespace wtmvs::model
