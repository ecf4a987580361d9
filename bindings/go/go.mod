module github.com/libxsq/libxsq/bindings/go

go 1.19
