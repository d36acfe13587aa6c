<?xml version="1.0" encoding="UTF-8"?>
<!-- A second FMI importer that shares no code with fmpy: JavaFMI (org.siani.javafmi:fmu-wrapper, Maven Central),
     driving one unit with its default inputs. tests/test_other_importers.py builds and runs it. -->
<project xmlns="http://maven.apache.org/POM/4.0.0" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
         xsi:schemaLocation="http://maven.apache.org/POM/4.0.0 http://maven.apache.org/xsd/maven-4.0.0.xsd">
  <modelVersion>4.0.0</modelVersion>
  <groupId>org.railcosim</groupId>
  <artifactId>javafmi-run</artifactId>
  <version>1</version>
  <properties>
    <maven.compiler.source>17</maven.compiler.source>
    <maven.compiler.target>17</maven.compiler.target>
    <project.build.sourceEncoding>UTF-8</project.build.sourceEncoding>
  </properties>
  <dependencies>
    <dependency>
      <groupId>org.siani.javafmi</groupId>
      <artifactId>fmu-wrapper</artifactId>
      <version>2.24.3</version>
    </dependency>
  </dependencies>
</project>
