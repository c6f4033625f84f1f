// The lambdas of a std::visit side by side, one per alternative:
// `std::visit(core::Overloaded{[](const A&) {…}, [](const B&) {…}}, v)`. An alternative without
// a lambda that takes it does not compile.
#pragma once

namespace fogrig::core {

template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

}  // namespace fogrig::core
