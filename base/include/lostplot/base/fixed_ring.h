// A first-in first-out ring of trivially copyable values whose storage is
// allocated once, at creation, for the online paths that must not allocate
// per sample (service::ImuSync, ImuDelayLine).
//
// The capacity is the caller's bound on what can wait. A push beyond it is
// an overflow: the ring then doubles its storage (the one allocation after
// creation), keeps every value in order and counts the event in grown(), so
// that the caller can say so (its bound was wrong: the input came faster
// than the config's rate, or was not drained). Nothing is ever dropped.
// Not thread-safe.
#pragma once

#include <cstddef>
#include <type_traits>
#include <vector>

namespace lostplot {

template <typename T>
class FixedRing {
  static_assert(std::is_trivially_copyable_v<T>, "FixedRing holds plain values");

 public:
  // `capacity` >= 1 values (0 is taken as 1).
  explicit FixedRing(std::size_t capacity) : data_(capacity == 0 ? 1 : capacity) {}

  // Appends `value`; grows (and counts it) when the ring is full.
  void push_back(const T& value) {
    if (size_ == data_.size()) Grow();
    data_[Index(size_)] = value;
    ++size_;
  }
  // Removes the oldest value. Requires !empty().
  void pop_front() {
    head_ = Index(1);
    --size_;
  }
  // The i-th oldest value (0: the oldest). Requires i < size().
  T& operator[](std::size_t i) { return data_[Index(i)]; }
  const T& operator[](std::size_t i) const { return data_[Index(i)]; }
  // The oldest and the newest value. Require !empty().
  T& front() { return data_[head_]; }
  const T& front() const { return data_[head_]; }
  T& back() { return data_[Index(size_ - 1)]; }
  const T& back() const { return data_[Index(size_ - 1)]; }
  // Removes every value (the storage stays).
  void clear() {
    head_ = 0;
    size_ = 0;
  }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  // Values it holds without growing.
  std::size_t capacity() const { return data_.size(); }
  // Overflows so far (each doubled the capacity).
  int grown() const { return grown_; }

 private:
  std::size_t Index(std::size_t i) const {
    const std::size_t j = head_ + i;
    return j < data_.size() ? j : j - data_.size();
  }
  void Grow() {
    std::vector<T> bigger(2 * data_.size());
    for (std::size_t i = 0; i < size_; ++i) bigger[i] = data_[Index(i)];
    data_.swap(bigger);
    head_ = 0;
    ++grown_;
  }

  std::vector<T> data_;
  std::size_t head_ = 0, size_ = 0;
  int grown_ = 0;
};

}  // namespace lostplot
