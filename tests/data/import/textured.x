xof 0302txt 0064
Mesh {
 3;
 0.0;0.0;0.0;,
 1.0;0.0;0.0;,
 0.0;1.0;0.0;;
 1;
 3;0,1,2;;
 MeshMaterialList {
  1;
  1;
  0;;
  Material {
   1.0;0.5;0.25;1.0;;
   0.0;
   0.0;0.0;0.0;;
   0.0;0.0;0.0;;
   TextureFilename {
    "TEXTURE";
   }
  }
 }
 MeshTextureCoords {
  3;
  0.0;0.0;,
  1.0;0.0;,
  0.0;1.0;;
 }
}
