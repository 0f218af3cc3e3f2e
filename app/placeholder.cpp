// placeholder so the library has a source; app owner replaces it.
namespace sluice {}
