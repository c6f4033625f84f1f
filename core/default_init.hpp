// Arrays of numbers that are not zero-filled when sized: resize(n) default-initialises the new
// elements (their values are indeterminate until written), so a column that a decoder fills
// whole is touched once — by the decoder, on its threads — instead of first by a serial
// memset (for 7.2 M samples of 4 gyros, ~200 ms of page faults and zeroing on one core of the
// development VM before the first chunk was decoded). value_type and its layout are the
// plain std::vector's; only resize() without a value and the (n) constructor differ. The owner
// writes every element before reading it.
#pragma once

#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace fogrig::core {

template <class T, class A = std::allocator<T>>
class DefaultInitAllocator : public A {
  using Traits = std::allocator_traits<A>;

 public:
  template <class U>
  struct rebind {
    using other = DefaultInitAllocator<U, typename Traits::template rebind_alloc<U>>;
  };
  using A::A;
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;  // default-init: no zero for arithmetic types
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    Traits::construct(static_cast<A&>(*this), p, std::forward<Args>(args)...);
  }
};

// A stored series' raw counts (storage::SampleReader::read_columns with rate_counts).
using CountColumn = std::vector<std::int32_t, DefaultInitAllocator<std::int32_t>>;

}  // namespace fogrig::core
