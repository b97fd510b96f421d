#include "io/usd/usd_runtime.h"

#include <pxr/sdf/layer.h>
#include <pxr/sdf/primSpec.h>

#include <iostream>

int main(int argc, char** argv) {
    celwater::io::initUsdRuntime();
    auto layer = pxr::SdfLayer::CreateNew(argc > 1 ? argv[1] : "/tmp/smoke.usdc");
    pxr::SdfPrimSpec::New(layer->GetPseudoRoot(), "World", pxr::SdfSpecifierDef, "Xform");
    layer->SetDefaultPrim(pxr::TfToken("World"));
    layer->Save();
    std::cout << "ok\n";
}
