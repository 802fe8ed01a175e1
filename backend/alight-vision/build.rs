//! Links Debian's libapriltag through pkg-config; fails the build with a sentence on how to
//! install it when it is missing (no bundled fallback copy).

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if let Err(e) = pkg_config::Config::new()
        .atleast_version("3.1")
        .probe("apriltag")
    {
        panic!(
            "alight-vision needs the system AprilTag library (libapriltag >= 3.1) found through \
             pkg-config: install libapriltag-dev: deploy/install-deps.sh ({e})"
        );
    }
}
