module example.com/consumer

go 1.19

require github.com/libxsq/libxsq/bindings/go v1.0.0

// A local checkout of the binding (docs/go.md): without it, go fetches the module path.
replace github.com/libxsq/libxsq/bindings/go => ../go
