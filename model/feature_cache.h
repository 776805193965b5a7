// FPN features of the views a dense run has already put through the network,
// so that an image serving several references (as a source of each, and as a
// reference) goes through the FPN once: least recently used first out, within
// a byte budget (WTMVS.feature_cache_mb).
#pragma once

#include <cstdint>
#include <list>
#include <string>
#include <unordered_map>
#include <utility>

#include "model/wtmvsnet.h"

namespace wtmvs::model {

class FeatureCache {
 public:
  // max_bytes 0: nothing is kept.
  explicit FeatureCache(int64_t max_bytes) : max_bytes_(max_bytes) {}

  // The features stored under `key` (made most recently used), or an empty
  // vector.
  ViewFeatures Find(const std::string& key);
  // Stores `features` under `key`, then drops the least recently used
  // entries until the cache holds at most max_bytes (a set larger than that
  // alone is not kept).
  void Insert(const std::string& key, ViewFeatures features);

  int64_t bytes() const { return bytes_; }
  size_t size() const { return entries_.size(); }
  int64_t hits() const { return hits_; }
  int64_t misses() const { return misses_; }

 private:
  using Entry = std::pair<std::string, ViewFeatures>;
  int64_t max_bytes_;
  int64_t bytes_ = 0, hits_ = 0, misses_ = 0;
  std::list<Entry> entries_;  // most recently used first
  std::unordered_map<std::string, std::list<Entry>::iterator> index_;
};

// The bytes of a view's features.
int64_t FeatureBytes(const ViewFeatures& features);

}  // namespace wtmvs::model
