#pragma once
// Fixed-capacity containers that never touch the heap after construction (ETL-style): functions take
// the size-erased IVector<T>&, so one function serves every capacity.
#include <cstddef>
#include <memory>

namespace dub4 {

template <typename T>
class IVector {
 public:
  T* data() { return data_; }
  const T* data() const { return data_; }
  std::size_t size() const { return size_; }
  std::size_t capacity() const { return capacity_; }
  bool empty() const { return size_ == 0; }
  bool full() const { return size_ == capacity_; }
  void clear() { size_ = 0; }
  // False (and nothing stored) when full: callers decide what dropping means.
  bool push_back(const T& v) {
    if (size_ == capacity_) return false;
    data_[size_++] = v;
    return true;
  }
  void resize(std::size_t n) { size_ = n < capacity_ ? n : capacity_; }
  T& operator[](std::size_t i) { return data_[i]; }
  const T& operator[](std::size_t i) const { return data_[i]; }
  T* begin() { return data_; }
  T* end() { return data_ + size_; }
  const T* begin() const { return data_; }
  const T* end() const { return data_ + size_; }

  IVector(const IVector&) = delete;
  IVector& operator=(const IVector&) = delete;

 protected:
  IVector(T* data, std::size_t capacity) : data_(data), capacity_(capacity) {}
  T* data_;
  std::size_t size_ = 0, capacity_;
};

// Storage inside the object: for small capacities known at compile time.
template <typename T, std::size_t N>
class FixedVector : public IVector<T> {
 public:
  FixedVector() : IVector<T>(storage_, N) {}

 private:
  T storage_[N];
};

// Storage allocated once, at construction (init time), with a capacity from the capacity table.
template <typename T>
class BoundedVector : public IVector<T> {
 public:
  explicit BoundedVector(std::size_t capacity)
      : IVector<T>(nullptr, capacity), storage_(std::make_unique<T[]>(capacity)) {
    this->data_ = storage_.get();
  }

 private:
  std::unique_ptr<T[]> storage_;
};

}  // namespace dub4
